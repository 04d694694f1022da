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
  several, the same interconnection with a command vector: plant ``x+ = A x + B_b beta +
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

#: Largest condition number of ``I - D_c D_su`` accepted (the algebraic loop).
LOOP_COND_MAX = 1e10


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
    import control as ct

    from aeroservo.controllers import DELAYED_SENSORS, Actuator, close_loop

    inputs, outputs = list(plant.input_labels), list(plant.output_labels)
    surf_in = [j for j, name in enumerate(inputs) if str(name).endswith("_deflection_rad")]
    if len(surf_in) <= 1:
        single = actuator.actuators[0] if hasattr(actuator, "actuators") else actuator
        return close_loop(plant, controller, speed_m_s=speed_m_s, actuator=single)
    names = [inputs[j][: -len("_deflection_rad")] for j in surf_in]
    acts = _actuators(actuator, names)
    dt = float(plant.dt)
    law = controller.for_march(speed_m_s=speed_m_s, dt_s=dt)
    expected = [f"{n}_command_rad" for n in names]
    if list(getattr(law, "outputs", ())) != expected:
        raise CaseError(
            f"controller outputs {list(getattr(law, 'outputs', ()))}: allowed {expected} "
            "(one command per surface, in the model's order)"
        )
    missing = [s for s in law.sensors if s not in outputs]
    if missing:
        raise CaseError(f"plant outputs {outputs} lack the controller's sensors {missing}")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (plant.A, plant.B, plant.C, plant.D))
    others = [j for j in range(len(inputs)) if j not in surf_in]
    n_u, m = len(names), len(law.sensors)
    Ac, Bc, Cc, Dc = (np.asarray(M, dtype=float) for M in law.realisation())
    n_c = int(np.sqrt(Ac.size))
    Ac, Bc, Cc, Dc = (
        Ac.reshape(n_c, n_c),
        Bc.reshape(n_c, m),
        Cc.reshape(n_u, n_c),
        Dc.reshape(n_u, m),
    )
    # actuators: block diagonal (A_a, B_a, C_a, D_a), one input/output per surface
    models = [(Actuator() if a is None else a).linear_model(dt) for a in acts]
    blocks = [tuple(np.asarray(M, dtype=float) for M in (m.A, m.B, m.C, m.D)) for m in models]
    Aa, Ba, Ca, Da = (_block_diag([b[i] for b in blocks]) for i in range(4))
    n_x, n_a = A.shape[0], Aa.shape[0]
    Bb, Bw, Db, Dw = B[:, surf_in], B[:, others], D[:, surf_in], D[:, others]
    # z = [x, xi]: z+ = Az z + Bz u + Bzw w, y = Cz z + Dzu u + Dw w
    Az = np.block([[A, Bb @ Ca], [np.zeros((n_a, n_x)), Aa]])
    Bz, Bzw = np.vstack([Bb @ Da, Ba]), np.vstack([Bw, np.zeros((n_a, len(others)))])
    Cz, Dzu = np.hstack([C, Db @ Ca]), Db @ Da
    sensors = list(law.sensors)
    delayed = [s for s in sensors if s in DELAYED_SENSORS]
    rows = [outputs.index(s) for s in delayed]
    n_z, n_d = n_x + n_a, len(delayed)
    n = n_z + n_d + n_c
    # X = [z, d, xc]; sensors s = Cs X + Dsu u + Dsw w
    Cs = np.zeros((len(sensors), n))
    Dsu = np.zeros((len(sensors), n_u))
    Dsw = np.zeros((len(sensors), len(others)))
    for i, s in enumerate(sensors):
        if s in delayed:
            Cs[i, n_z + delayed.index(s)] = 1.0
        else:
            r = outputs.index(s)
            Cs[i, :n_z], Dsu[i], Dsw[i] = Cz[r], Dzu[r], Dw[r]
    Ao, Bo, Bwo = np.zeros((n, n)), np.zeros((n, n_u)), np.zeros((n, len(others)))
    Ao[:n_z, :n_z], Bo[:n_z], Bwo[:n_z] = Az, Bz, Bzw
    Ao[n_z : n_z + n_d, :n_z], Bo[n_z : n_z + n_d], Bwo[n_z : n_z + n_d] = (
        Cz[rows],
        Dzu[rows],
        Dw[rows],
    )
    Ao[n_z + n_d :, n_z + n_d :] = Ac
    Ao[n_z + n_d :] += Bc @ Cs
    Bo[n_z + n_d :] += Bc @ Dsu
    Bwo[n_z + n_d :] += Bc @ Dsw
    loop = np.eye(n_u) - Dc @ Dsu
    if np.linalg.cond(loop) > LOOP_COND_MAX:
        raise CaseError(
            f"I - D_c D_s = {loop.tolist()} is singular: the controller's direct gain cancels "
            "the loop's feedthrough (algebraically ill-posed loop)"
        )
    Cx = np.zeros((n_u, n))
    Cx[:, n_z + n_d :] = Cc
    Ku, Kw = np.linalg.solve(loop, Cx + Dc @ Cs), np.linalg.solve(loop, Dc @ Dsw)
    Cy = np.zeros((C.shape[0], n))
    Cy[:, :n_z] = Cz
    Cb = np.zeros((n_u, n))
    Cb[:, n_x:n_z] = Ca
    out_C = [Cy + Dzu @ Ku]
    out_D = [Dw + Dzu @ Kw]
    labels = list(outputs)
    for k, name in enumerate(names):
        out_C += [Ku[[k]], (Cb + Da @ Ku)[[k]]]
        out_D += [Kw[[k]], (Da @ Kw)[[k]]]
        labels += [f"{name}_command_rad", f"{name}_deflection_rad"]
    main = names.index("aileron") if "aileron" in names else 0
    if names[main] != "aileron":
        out_C += [Ku[[main]], (Cb + Da @ Ku)[[main]]]
        out_D += [Kw[[main]], (Da @ Kw)[[main]]]
        labels += [signals.AILERON_COMMAND, signals.AILERON_DEFLECTION]
    states = (
        list(plant.state_labels)
        + [f"actuator_{k}_{i}" for k, b in enumerate(blocks) for i in range(b[0].shape[0])]
        + [f"delay_{s}" for s in delayed]
        + [f"controller_x{i}" for i in range(n_c)]
    )
    return ct.ss(
        Ao + Bo @ Ku,
        Bwo + Bo @ Kw,
        np.vstack(out_C),
        np.vstack(out_D),
        dt,
        inputs=[inputs[j] for j in others],
        outputs=labels,
        states=states,
        name=f"{plant.name}_closed",
    )


def _actuators(actuator, names) -> list:
    if actuator is None:
        return [None] * len(names)
    if not hasattr(actuator, "actuators"):
        raise CaseError(
            f"actuator: one Actuator for the {len(names)} surfaces {names}; allowed: a "
            "SurfaceActuators"
        )
    if list(actuator.names) != list(names):
        raise CaseError(
            f"actuator: surfaces {list(actuator.names)}; allowed: the model's {names}, in order"
        )
    return list(actuator.actuators)


def _block_diag(mats) -> np.ndarray:
    rows = sum(m.shape[0] for m in mats)
    cols = sum(m.shape[1] for m in mats)
    out = np.zeros((rows, cols))
    r = c = 0
    for m in mats:
        out[r : r + m.shape[0], c : c + m.shape[1]] = m
        r, c = r + m.shape[0], c + m.shape[1]
    return out
