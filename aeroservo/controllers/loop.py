r"""The discrete linear closed loop exactly as the march applies a controller.

The one place that knows how the march closes a loop (docs/control.md, "Timing"): design
certification, closed-loop flutter sweeps and the verification all use :func:`close_loop`.

Plant (a wing linear model, e.g. ``aeroservo.linear.linearize``; discrete, one march step):

.. math::

    x_{k+1} = A x_k + B_\beta \beta_k + B_w w_k, \qquad
    y_k = C x_k + D_\beta \beta_k + D_w w_k

Actuator ``u -> beta`` (:meth:`Actuator.linear_model`, states ``xi``), controller
``u_k = C_c x_{c,k} + D_c s_k``, ``x_{c,k+1} = A_c x_{c,k} + B_c s_k`` on the sensor vector
``s_k``: the plant's sensor rows at step k, except the delayed channels
(:data:`~aeroservo.controllers.base.DELAYED_SENSORS`: accelerations, root bending moment),
which read the value of step k-1 through one delay state each, ``d_{k+1} = y_{k}``. The
algebraic loop (the sensor rows' direct dependence on ``u`` through ``D_beta D_a``) is solved
with ``(I - D_c D_s)^{-1}``.

**Several surfaces** (a ``[[control_surfaces]]`` wing, inputs ``<surface>_deflection_rad``):
a law with one command per surface (``outputs = ("<surface>_command_rad", ...)`` in the
model's order) closes every surface input, each through its own actuator (a
:class:`~aeroservo.controllers.SurfaceActuators`, or ideal), with the command vector ``u``
and the algebraic loop ``(I - D_c D_su) u = ...`` solved once; a one-command law on such a
model is refused (:func:`single_surface_inputs`: select one surface).
"""

from __future__ import annotations

import control as ct
import numpy as np

from aeroservo import signals
from aeroservo.controllers.actuators import Actuator
from aeroservo.controllers.base import DELAYED_SENSORS, Controller
from aeroservo.errors import CaseError

__all__ = ["close_loop", "noise_input_name", "single_surface_inputs"]

#: Condition number beyond which ``I - D_c D_s`` is taken as singular.
_LOOP_COND_MAX = 1e12
#: The same for a law on several surfaces (the value verify.surfaces used before the loop
#: moved here, kept so its loops are unchanged).
_SURFACES_COND_MAX = 1e10


def noise_input_name(sensor: str) -> str:
    """Name of the closed loop's measurement-noise input on ``sensor`` (its unit)."""
    return f"noise_{sensor}"


def _plant_matrices(plant):
    if not isinstance(plant, ct.StateSpace):
        raise CaseError(f"plant is a {type(plant).__name__}; a control.StateSpace is required")
    dt = plant.dt
    if dt is None or dt is True or not (float(dt) > 0):
        raise CaseError(
            f"plant.dt = {dt!r}: close_loop needs a discrete plant with the march's step "
            "(the model of aeroservo.linear.linearize)"
        )
    return tuple(np.asarray(M, dtype=float) for M in (plant.A, plant.B, plant.C, plant.D))


def single_surface_inputs(inputs) -> None:
    """Refuse a model with several control-surface inputs where a stage is single-input.

    Parameters
    ----------
    inputs : sequence of str
        The model's input names.

    Raises
    ------
    CaseError
        More than one ``*_deflection_rad`` input (name the spec's ``control_surface``).
    """
    surfaces = [name for name in inputs if str(name).endswith("_deflection_rad")]
    if len(surfaces) > 1:
        raise CaseError(
            f"control_surface: the model has {len(surfaces)} surface inputs {surfaces} and this "
            "stage is single-input; allowed: select one with the spec's control_surface"
        )


def close_loop(
    plant: ct.StateSpace,
    controller: Controller,
    *,
    speed_m_s: float,
    actuator: Actuator | None = None,
    hold: str = "foh",
    noise_inputs: bool = False,
) -> ct.StateSpace:
    """Discrete closed loop of a wing model with a controller and an actuator.

    Why long: the one-surface interconnection written out once, block by block in the
    order of the module's equations (the several-surface one is :func:`_surfaces_loop`).

    Parameters
    ----------
    plant : control.StateSpace
        Discrete wing model, sample time = the march's step; input
        ``aileron_deflection_rad`` (other inputs, e.g. ``gust_velocity_m_s``, stay inputs of
        the loop) and outputs named by :mod:`aeroservo.signals` containing the controller's
        sensors (deviations from the operating point, SI).
    controller : Controller
        Bound to ``speed_m_s`` and the plant's step with ``for_march`` (Tustin for a
        continuous controller; a discrete one must have the plant's sample time).
    speed_m_s : float
        Flight speed of the plant [m/s] (gain schedules).
    actuator : Actuator or SurfaceActuators, optional
        Default: ideal (``beta = u``). Its limits are not part of a linear model. With
        several surfaces a :class:`~aeroservo.controllers.SurfaceActuators` (the model's
        surfaces, in order).
    hold : {"foh", "zoh"}
        Discretisation of a lag actuator (:meth:`Actuator.linear_model`); ``"foh"`` is what
        the march integrates.
    noise_inputs : bool
        Add one input ``noise_<sensor>`` per sensor, added to the reading the controller
        sees (after the delay, as the march adds its seeded noise).

    Returns
    -------
    control.StateSpace
        States: the plant's, the actuator's, ``delay_<sensor>`` per delayed sensor, the
        controller's (``controller_x<i>``). Inputs: the plant's inputs other than the
        aileron (then the noise inputs). Outputs: the plant's outputs, then
        ``aileron_command_rad`` and ``aileron_deflection_rad``. Sample time: the plant's.
        Several surfaces: the plant's outputs, then per surface ``<name>_command_rad`` and
        ``<name>_deflection_rad``, and the primary surface's (``aileron``, else the first)
        under the one-surface names when it is not named ``aileron``.

    Raises
    ------
    CaseError
        A continuous plant, a missing aileron input or sensor output, a controller sample
        time other than the plant's, or a singular algebraic loop.
    """
    A, B, C, D = _plant_matrices(plant)
    dt = float(plant.dt)
    inputs, outputs = list(plant.input_labels), list(plant.output_labels)
    several = _several_surfaces(plant, controller, speed_m_s, actuator, hold, noise_inputs)
    if several is not None:
        return several
    single_surface_inputs(inputs)
    if signals.AILERON_DEFLECTION not in inputs:
        raise CaseError(
            f"plant inputs {inputs} hold no {signals.AILERON_DEFLECTION!r} (the deflection the "
            "actuator sets)"
        )
    law = controller.for_march(speed_m_s=speed_m_s, dt_s=dt)
    missing = [s for s in law.sensors if s not in outputs]
    if missing:
        raise CaseError(f"plant outputs {outputs} lack the controller's sensors {missing}")
    Ac, Bc, Cc, Dc = (np.asarray(M, dtype=float) for M in law.realisation())
    act = (actuator or Actuator()).linear_model(dt, hold=hold)
    Aa, Ba, Ca, Da = (np.asarray(M, dtype=float) for M in (act.A, act.B, act.C, act.D))

    i_beta = inputs.index(signals.AILERON_DEFLECTION)
    others = [j for j in range(len(inputs)) if j != i_beta]
    Bb, Bw = B[:, [i_beta]], B[:, others]
    Db, Dw = D[:, [i_beta]], D[:, others]
    n_x, n_a, n_c, n_w = A.shape[0], Aa.shape[0], Ac.shape[0], len(others)
    p = C.shape[0]

    # plant + actuator, input u: z = [x, xi]
    Az = np.block([[A, Bb @ Ca], [np.zeros((n_a, n_x)), Aa]])
    Bz = np.vstack([Bb @ Da, Ba])
    Bzw = np.vstack([Bw, np.zeros((n_a, n_w))])
    Cz = np.hstack([C, Db @ Ca])
    Dzu = Db @ Da
    n_z = n_x + n_a

    sensors = list(law.sensors)
    delayed = [s for s in sensors if s in DELAYED_SENSORS]
    n_d, m = len(delayed), len(sensors)
    n_noise = m if noise_inputs else 0
    n_in = n_w + n_noise
    n = n_z + n_d + n_c
    zs, cs = slice(0, n_z), slice(n_z + n_d, n)

    # sensor vector s = Cs X + Dsu u + Dsw [w, noise]
    Cs = np.zeros((m, n))
    Dsu = np.zeros((m, 1))
    Dsw = np.zeros((m, n_in))
    for i, name in enumerate(sensors):
        r = outputs.index(name)
        if name in delayed:
            Cs[i, n_z + delayed.index(name)] = 1.0
        else:
            Cs[i, zs] = Cz[r]
            Dsu[i] = Dzu[r]
            Dsw[i, :n_w] = Dw[r]
        if noise_inputs:
            Dsw[i, n_w + i] = 1.0

    # open-loop update in (X, u, [w, noise])
    Ao = np.zeros((n, n))
    Bo = np.zeros((n, 1))
    Bwo = np.zeros((n, n_in))
    Ao[zs, zs] = Az
    Bo[zs] = Bz
    Bwo[zs, :n_w] = Bzw
    for j, name in enumerate(delayed):
        r = outputs.index(name)
        Ao[n_z + j, zs] = Cz[r]
        Bo[n_z + j] = Dzu[r]
        Bwo[n_z + j, :n_w] = Dw[r]
    Ao[cs, cs] = Ac
    Ao[cs] += Bc @ Cs
    Bo[cs] += Bc @ Dsu
    Bwo[cs] += Bc @ Dsw

    # u = Cc xc + Dc s  ->  (I - Dc Dsu) u = (Cc_X + Dc Cs) X + Dc Dsw w
    loop = np.eye(1) - Dc @ Dsu
    if np.linalg.cond(loop) > _LOOP_COND_MAX:
        raise CaseError(
            f"I - D_c D_s = {loop.ravel().tolist()} is singular: the controller's direct gain "
            "cancels the loop's feedthrough (algebraically ill-posed loop)"
        )
    Cc_X = np.zeros((1, n))
    Cc_X[:, cs] = Cc
    Ku = np.linalg.solve(loop, Cc_X + Dc @ Cs)
    Kw = np.linalg.solve(loop, Dc @ Dsw)

    A_cl = Ao + Bo @ Ku
    B_cl = Bwo + Bo @ Kw
    Cy = np.zeros((p, n))
    Cy[:, zs] = Cz
    Dyw = np.zeros((p, n_in))
    Dyw[:, :n_w] = Dw
    C_rows = [Cy + Dzu @ Ku, Ku]
    D_rows = [Dyw + Dzu @ Kw, Kw]
    # deflection beta = Ca xi + Da u
    Cb = np.zeros((1, n))
    Cb[:, n_x:n_z] = Ca
    C_rows.append(Cb + Da @ Ku)
    D_rows.append(Da @ Kw)
    C_cl, D_cl = np.vstack(C_rows), np.vstack(D_rows)

    states = (
        list(plant.state_labels)
        + list(act.state_labels)
        + [f"delay_{s}" for s in delayed]
        + [f"controller_x{i}" for i in range(n_c)]
    )
    in_names = [inputs[j] for j in others] + (
        [noise_input_name(s) for s in sensors] if noise_inputs else []
    )
    return ct.ss(
        A_cl,
        B_cl,
        C_cl,
        D_cl,
        dt,
        inputs=in_names,
        outputs=outputs + [signals.AILERON_COMMAND, signals.AILERON_DEFLECTION],
        states=states,
        name=f"{plant.name}_closed",
    )


def _several_surfaces(plant, controller, speed_m_s, actuator, hold, noise_inputs):
    """The loop of a law with one command per surface on a model with several surface
    inputs (:func:`_surfaces_loop`); None for every other pair (the one-surface path)."""
    if sum(str(name).endswith("_deflection_rad") for name in plant.input_labels) <= 1:
        return None
    law = controller.for_march(speed_m_s=speed_m_s, dt_s=float(plant.dt))
    if getattr(law, "outputs", None) is None:
        return None
    if noise_inputs:
        raise CaseError("noise_inputs = True with a law on several surfaces; allowed: False")
    return _surfaces_loop(plant, law, actuator=actuator, hold=hold)


def _surfaces_loop(plant, law, *, actuator, hold: str) -> ct.StateSpace:
    """:func:`close_loop` of a model with several surface inputs and a law with one command
    per surface (see :func:`close_loop`'s notes)."""
    inputs, outputs = list(plant.input_labels), list(plant.output_labels)
    surf_in = [j for j, name in enumerate(inputs) if str(name).endswith("_deflection_rad")]
    names = [inputs[j][: -len("_deflection_rad")] for j in surf_in]
    acts = _actuators(actuator, names)
    dt = float(plant.dt)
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
    models = [(Actuator() if a is None else a).linear_model(dt, hold=hold) for a in acts]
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
    if np.linalg.cond(loop) > _SURFACES_COND_MAX:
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
