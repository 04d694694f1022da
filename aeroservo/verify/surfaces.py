"""The wing's control surfaces as verification judges them: limits, actuators, the loop.

A case names its surfaces either as ``[aileron]`` (one surface, the thesis's) or as a
``[[control_surfaces]]`` list, each with its own deflection and rate limits and actuator
model. Everything in :mod:`aeroservo.verify` that needs an actuator or a limit reads it here:

- :func:`case_actuator`: what the march flies. An ``[aileron]`` case gets the ideal actuator
  with the aileron's limits (as it always did, bit for bit); a ``[[control_surfaces]]`` case
  with one surface gets that surface's own actuator (dynamics and limits); with several
  surfaces a :class:`~aeroservo.controllers.SurfaceActuators` (one per surface).
- :func:`surface_limits`: ``{surface name: (max deflection [rad], max rate [rad/s])}`` of an
  actuator (or of the case's).
- :func:`surface_histories`: each surface's deflection and rate in a march's dataset.
- :func:`primary_surface`: the surface whose channels the march also writes under the
  one-surface names (``aileron_deflection_rad``): the one named ``aileron``, else the first.
- :func:`surface_closed_loop`: the discrete linear closed loop of a wing model with a law
  that drives several surfaces (one command per surface, one actuator each). A model with
  one surface input is closed by :func:`aeroservo.controllers.close_loop` itself; with
  several, ``close_loop`` too (its home since MIMO22): the same interconnection with a
  command vector: plant ``x+ = A x + B_b beta +
  B_w w``, actuators ``xi_k+ = A_k xi_k + B_k u_k``, ``beta_k = C_k xi_k + D_k u_k``, sensors
  (a delayed one read one step late, as the march reads it), law ``xc+ = A_c xc + B_c s``,
  ``u = C_c xc + D_c s``; the algebraic loop ``(I - D_c D_su) u = ...`` solved once.
"""

from __future__ import annotations

import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "case_actuator",
    "primary_surface",
    "surface_closed_loop",
    "surface_limits",
    "surface_histories",
]


def primary_surface(case):
    """The surface the march also reports under the one-surface names (``aileron_*``).

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> primary_surface(load_case("luton1991-two-surface")).name
    'aileron'
    """
    surfaces = case.surfaces
    if not surfaces:
        raise CaseError(f"case {case.name!r}: no control surface (aileron.enabled = false)")
    names = [sf.name for sf in surfaces]
    return surfaces[names.index("aileron")] if "aileron" in names else surfaces[0]


def case_actuator(case):
    """The actuator verification flies on ``case`` (see the module notes).

    Examples
    --------
    >>> import math
    >>> from aeroservo.config import load_case
    >>> act = case_actuator(load_case("luton1991"))
    >>> round(math.degrees(act.max_deflection_rad), 6), act.order
    (15.0, 0)
    >>> case_actuator(load_case("luton1991-two-surface")).names
    ('flap', 'aileron')
    """
    from aeroservo.controllers import Actuator, SurfaceActuators

    if not case.control_surfaces:
        a = case.aileron
        return Actuator(max_deflection_rad=a.max_deflection_rad, max_rate_rad_s=a.max_rate_rad_s)
    bank = SurfaceActuators.from_case(case)
    return bank.actuators[0] if bank.n_surfaces == 1 else bank


def surface_limits(case, actuator=None) -> dict:
    """``{surface name: (max deflection [rad], max rate [rad/s])}``.

    Parameters
    ----------
    case : WingCase
    actuator : Actuator or SurfaceActuators, optional
        Default: :func:`case_actuator`. A single actuator stands for the case's one surface.

    Examples
    --------
    >>> import math
    >>> from aeroservo.config import load_case
    >>> lim = surface_limits(load_case("luton1991-two-surface"))
    >>> {k: round(math.degrees(v[0]), 3) for k, v in lim.items()}
    {'flap': 15.0, 'aileron': 15.0}
    """
    act = case_actuator(case) if actuator is None else actuator
    if hasattr(act, "actuators"):
        return {
            name: (float(a.max_deflection_rad), float(a.max_rate_rad_s))
            for name, a in zip(act.names, act.actuators, strict=True)
        }
    if len(case.surfaces) > 1:
        raise CaseError(
            f"actuator: one Actuator for the {len(case.surfaces)} surfaces "
            f"{list(case.surface_names)}; allowed: a SurfaceActuators"
        )
    name = case.surface_names[0] if case.surfaces else "aileron"
    return {name: (float(act.max_deflection_rad), float(act.max_rate_rad_s))}


def surface_histories(dataset, names) -> dict:
    """Per surface the deflection [rad] and rate [rad/s] histories of a march.

    ``dataset`` is the march's (:func:`aeroservo.coupled.march.simulate`): several surfaces
    have a channel each (``<name>_deflection_rad``, ``<name>_rate_rad_s``), one surface the
    one-surface channels.

    Returns
    -------
    dict
        ``{name: (deflection, rate)}``, each an ndarray over the march's samples.

    Examples
    --------
    >>> import xarray as xr
    >>> ds = xr.Dataset({"flap_deflection_rad": ("time", [0.0, 0.01]),
    ...                  "flap_rate_rad_s": ("time", [0.0, 2.0]),
    ...                  "aileron_deflection_rad": ("time", [0.0, -0.02]),
    ...                  "aileron_rate_rad_s": ("time", [0.0, -4.0])})
    >>> got = surface_histories(ds, ["flap", "aileron"])
    >>> got["aileron"][1].tolist()
    [0.0, -4.0]
    """
    out = {}
    for name in names:
        key = f"{name}_deflection_rad"
        if len(names) > 1 and key in dataset:
            beta, rate = dataset[key].values, dataset[f"{name}_rate_rad_s"].values
        else:
            beta = dataset[signals.AILERON_DEFLECTION].values
            rate = dataset[signals.ACTUATOR_RATE].values
        out[name] = (np.asarray(beta, dtype=float), np.asarray(rate, dtype=float))
    return out


def surface_closed_loop(plant, controller, *, speed_m_s: float, actuator=None):
    """Discrete closed loop of a wing model with a law on one or several surfaces.

    Parameters
    ----------
    plant : control.StateSpace
        Discrete wing model; inputs one ``<surface>_deflection_rad`` per surface (then the
        gust), outputs containing the law's sensors.
    controller : Controller
        With several surface inputs its outputs are ``<surface>_command_rad`` in the
        model's surface order.
    speed_m_s : float
        Flight speed [m/s] (schedules, bands).
    actuator : Actuator or SurfaceActuators, optional
        One per surface (default: ideal).

    Returns
    -------
    control.StateSpace
        One surface: :func:`aeroservo.controllers.close_loop`'s loop. Several: inputs the
        plant's other inputs; outputs the plant's, then per surface ``<name>_command_rad``
        and ``<name>_deflection_rad``, and the primary surface's (``aileron``, else the
        first) under the one-surface names when it is not named ``aileron``.

    Examples
    --------
    A one-mode plant with two surfaces and a law that drives only the second: the loop's
    eigenvalues are those of the one-surface loop with that surface.

    >>> import control as ct
    >>> from aeroservo.controllers import StateSpaceController, close_loop
    >>> A = np.array([[0.99, 0.05], [-0.4, 0.98]])
    >>> B = np.array([[0.0, 0.0, 0.01], [0.02, 0.03, 0.1]])
    >>> C, D = np.array([[0.0, 1.0]]), np.zeros((1, 3))
    >>> two = ct.ss(A, B, C, D, 0.01, inputs=["flap_deflection_rad", "aileron_deflection_rad",
    ...             "gust_velocity_m_s"], outputs=["twist_rate_rad_s"])
    >>> law = StateSpaceController(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((2, 0)),
    ...     [[0.0], [-0.5]], ["twist_rate_rad_s"], outputs=("flap_command_rad",
    ...     "aileron_command_rad"))
    >>> one = ct.ss(A, B[:, 1:], C, D[:, 1:], 0.01, inputs=["aileron_deflection_rad",
    ...             "gust_velocity_m_s"], outputs=["twist_rate_rad_s"])
    >>> single = StateSpaceController(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)),
    ...     [[-0.5]], ["twist_rate_rad_s"])
    >>> z2 = np.sort_complex(np.linalg.eigvals(surface_closed_loop(two, law, speed_m_s=50.0).A))
    >>> z1 = np.sort_complex(np.linalg.eigvals(close_loop(one, single, speed_m_s=50.0).A))
    >>> bool(np.allclose(z2, z1, atol=1e-14))
    True
    """
    from aeroservo.controllers import close_loop

    surf_in = [name for name in plant.input_labels if str(name).endswith("_deflection_rad")]
    if len(surf_in) <= 1:
        single = actuator.actuators[0] if hasattr(actuator, "actuators") else actuator
        return close_loop(plant, controller, speed_m_s=speed_m_s, actuator=single)
    return close_loop(plant, controller, speed_m_s=speed_m_s, actuator=actuator)
