"""Control design on state-space models: design plants, reduction, LQR/LQG, fixed-structure
multi-model synthesis (CasADi; the only package that imports it), certificates and specs.

Like python-control, it works on ``control.StateSpace`` models and never imports the
simulator (``coupled``, ``aero``) or the linearisation; ``aeroservo.workflows.design``
builds the wing models and calls it (docs/design.md).
"""
