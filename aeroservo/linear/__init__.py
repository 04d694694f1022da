"""The wing's linear models: finite-difference linearisation of the coupled UVLM-beam
system about a static equilibrium (:mod:`~aeroservo.linear.linearize`) and identification
from the nonlinear simulator's responses (:mod:`~aeroservo.linear.simid`).

Generic LTI tools are in :mod:`aeroservo.lti`; flutter, p-k and the velocity-feedback loci
in :mod:`aeroservo.aeroelastic`.
"""

from aeroservo.linear.linearize import LinearModel, linearize
from aeroservo.linear.simid import (
    IdentifiedMode,
    PrescribedAileron,
    SimIdResult,
    SimIdSettings,
    identify_from_responses,
    identify_from_simulator,
)

__all__ = [
    "IdentifiedMode",
    "LinearModel",
    "PrescribedAileron",
    "SimIdResult",
    "SimIdSettings",
    "identify_from_responses",
    "identify_from_simulator",
    "linearize",
]
