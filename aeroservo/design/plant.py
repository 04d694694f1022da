r"""The design plant: control and disturbance inputs, measured and performance outputs.

From a discrete wing model (inputs ``aileron_deflection_rad``, ``gust_velocity_m_s``; outputs
named by :mod:`aeroservo.signals`) :func:`design_plant` builds

.. math::

    x_{k+1} = A x_k + B_u u_k + B_w w_k, \qquad
    y_k = C_y x_k + D_{yu} u_k + D_{yw} w_k, \qquad
    z_k = C_z x_k + D_{zu} u_k + D_{zw} w_k,

with ``u`` the aileron command [rad], ``w`` the gust [m/s], ``y`` the sensors exactly as the
march hands them to a controller, and ``z`` the performance outputs divided by their
allowed maxima (Bryson's rule: each performance signal at its maximum contributes 1).

What the plant adds to the wing model, so that it holds the same sample, hold and delay as
the march (docs/development/briefs-2026-12-15.md, "how the march applies a controller"):

- **Delayed sensors are one step late**: the march gives a law the accelerations and the
  root bending moment of the last accepted step
  (:data:`aeroservo.controllers.DELAYED_SENSORS`), so each such channel gets a delay state
  ``d_{k+1} = C_a x_k + D_a (u_k, w_k)``, ``y_a,k = d_k`` (as
  :func:`aeroservo.controllers.close_loop`; tested equal).
- **The aileron rate** is the backward difference ``(delta_k - delta_{k-1}) / dt`` (the
  march forms it the same way), with one state holding the previous deflection.
- **The actuator**: :meth:`aeroservo.controllers.Actuator.linear_model` at the step with
  the march's first-order hold (ideal by default: deflection = command).

The scaled performance vector is ``z = [p_1/p_1max, ..., delta/delta_max, rate/rate_max]``
(with a :class:`ModalWeighting`, the weighted modal velocities come before the aileron rows
and the modal noise inputs after the gust);
the gust channel is scaled so that the discrete white noise ``w_k`` of unit variance is a
continuous white gust of intensity ``W`` [m^2/s] (variance ``W / dt`` per sample), which
makes the H2 norms of models with different time steps comparable.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import scipy.linalg

from aeroservo import signals
from aeroservo.controllers import DELAYED_SENSORS, Actuator
from aeroservo.errors import CaseError

__all__ = [
    "DesignPlant",
    "ModalWeighting",
    "design_plant",
    "dryden_filter",
    "surface_names",
    "torsion_mode_model",
    "torsion_mode_plant",
]

#: Sensors a design may feed back (the march's sensor channels).
ALLOWED_SENSORS = (
    signals.BENDING_VELOCITY,
    signals.TWIST_RATE,
    signals.BENDING_ACCELERATION,
    signals.TWIST_ACCELERATION,
    signals.ROOT_BENDING_MOMENT,
    signals.TIP_BENDING,
    signals.TIP_TWIST,
)


@dataclasses.dataclass(frozen=True, eq=False)
class DesignPlant:
    """A wing model arranged for control design (see the module notes).

    Attributes
    ----------
    system : control.StateSpace
        Discrete, inputs ``[aileron_command_rad, gust_velocity_m_s]`` (the gust scaled to
        unit-variance noise), outputs ``sensors`` (physical units, as the march gives them)
        then ``performance`` (scaled, dimensionless).
    sensors : tuple of str
        Measured signals (``aeroservo.signals`` names).
    performance : tuple of str
        Performance signals before scaling; the last two are the aileron deflection and rate.
    performance_max : ndarray, shape (n_z,)
        Allowed maxima of the performance signals (their units) [Bryson].
    gust_scale : float
        Physical gust per unit of the scaled gust input, ``sqrt(W / dt)`` [m/s]; with a gust
        filter, the filter's white noise per unit of the input, ``sqrt(1 / dt)``.
    speed_m_s : float
        Speed of the model [m/s] (NaN when not known).
    n_wing_states : int
        States of the wing model (the first ones); the rest are actuator, rate and delay
        (and the gust filter's, last, when there is one).
    gust_filter : dict or None
        ``{"kind": "dryden", "length_m", "rms_m_s"}`` of a shaped gust input, or None
        (white gust).
    controls : tuple of str
        The control inputs, the first columns of ``system``: ``("aileron_command_rad",)``
        for one surface, ``("<surface>_command_rad", ...)`` in the case's order for several
        (then ``performance`` ends with each surface's deflection and rate, surface by
        surface).
    """

    system: ct.StateSpace
    sensors: tuple
    performance: tuple
    performance_max: np.ndarray
    gust_scale: float
    speed_m_s: float
    n_wing_states: int
    gust_filter: dict | None = None
    controls: tuple = (signals.AILERON_COMMAND,)

    @property
    def dt_s(self) -> float:
        return float(self.system.dt)

    @property
    def n_u(self) -> int:
        """Control inputs (one per commanded surface)."""
        return len(self.controls)

    @property
    def n_y(self) -> int:
        return len(self.sensors)

    @property
    def n_z(self) -> int:
        return len(self.performance)

    def matrices(self):
        """``A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw`` as float arrays.

        Examples
        --------
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
        >>> A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw = plant.matrices()
        >>> A.shape, Cy.shape, Cz.shape   # 3 states, 1 sensor, 3 performance outputs
        ((3, 3), (1, 3), (3, 3))
        """
        A, B, C, D = (
            np.asarray(M, dtype=float)
            for M in (self.system.A, self.system.B, self.system.C, self.system.D)
        )
        ny, nu = self.n_y, self.n_u
        return (
            A,
            B[:, :nu],
            B[:, nu:],
            C[:ny],
            D[:ny, :nu],
            D[:ny, nu:],
            C[ny:],
            D[ny:, :nu],
            D[ny:, nu:],
        )

    def sensor_plant(self) -> ct.StateSpace:
        """The command-to-sensors channel (``n_u`` inputs, ``n_y`` outputs).

        Examples
        --------
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
        >>> plant.sensor_plant().output_labels
        ['twist_rate_rad_s']
        """
        A, Bu, _, Cy, Dyu, *_ = self.matrices()
        return ct.ss(
            A, Bu, Cy, Dyu, self.dt_s, inputs=list(self.controls), outputs=list(self.sensors)
        )


@dataclasses.dataclass(frozen=True, eq=False)
class ModalWeighting:
    """Modal terms of an LQG design plant: kinetic-energy weights and fictitious modal noise.

    A flutter-suppression LQG weighs the tip twist, which the higher torsion modes barely
    move, so nothing in its cost asks it to damp them, and its Kalman predictor, driven by the
    gust alone, estimates them with the open-loop damping they have; both kinds of pole then
    sit at the modes' own (light) damping. Naming a mode here adds, for each mode ``k``
    (mass-normalised in-vacuo shape ``phi_k``, modal velocity ``eta_dot_k = phi_k^T M qdot``):

    - a performance output ``eta_dot_k / sqrt(2 E_k)`` (Bryson: the mode's kinetic energy
      ``eta_dot_k^2 / 2`` at ``E_k`` costs as much as the tip twist at its limit), placed
      before the aileron rows, which the regulator damps;
    - a disturbance input ``sqrt(2 N_k) phi_k`` on ``qdot`` (a modal velocity jump of kinetic
      energy ``N_k`` per sample), which the Kalman predictor, whose process noise is every
      disturbance column, then tracks faster (the dual of the weight).

    Both act only through the design: the full-order plants the law is certified on carry
    neither.

    Attributes
    ----------
    mode_shapes : ndarray, shape (n_q, n_m)
        Mass-normalised shapes of the weighted modes, in the wing model's ``q`` [-].
    mass_matrix : ndarray, shape (n_q, n_q)
        Generalised mass of ``q`` (``phi^T M phi = I``).
    energy_J : ndarray, shape (n_m,)
        ``E_k`` [J], > 0, or ``inf`` (no weight on that mode).
    noise_energy_J : ndarray, shape (n_m,)
        ``N_k`` [J per sample], >= 0 (0: no noise on that mode).
    labels : tuple of str
        Names of the modes (e.g. ``"mode4"``), for the signal names.
    """

    mode_shapes: np.ndarray
    mass_matrix: np.ndarray
    energy_J: np.ndarray
    noise_energy_J: np.ndarray
    labels: tuple

    def __post_init__(self):
        phi = np.atleast_2d(np.asarray(self.mode_shapes, dtype=float))
        n_m = phi.shape[1]
        for name in ("energy_J", "noise_energy_J"):
            v = np.broadcast_to(np.asarray(getattr(self, name), dtype=float), (n_m,))
            object.__setattr__(self, name, v.copy())
        object.__setattr__(self, "mode_shapes", phi)
        if not np.all(self.energy_J > 0) or np.any(np.isnan(self.energy_J)):
            raise CaseError(
                f"modal energy_J = {self.energy_J.tolist()}: each must be > 0 (inf: no weight)"
            )
        if not (np.all(np.isfinite(self.noise_energy_J)) and np.all(self.noise_energy_J >= 0)):
            raise CaseError(
                f"modal noise_energy_J = {self.noise_energy_J.tolist()}: each must be finite, >= 0"
            )
        if len(self.labels) != n_m:
            raise CaseError(f"modal labels {list(self.labels)}: one per mode shape ({n_m})")

    def velocity_rows(self) -> np.ndarray:
        """``(n_m, n_q)``: ``eta_dot = rows @ qdot``.

        Examples
        --------
        With unit masses and the identity's first column as the mode, the row picks ``qdot_1``:

        >>> import numpy as np
        >>> from aeroservo.design.plant import ModalWeighting
        >>> w = ModalWeighting(mode_shapes=np.eye(2)[:, :1], mass_matrix=np.eye(2),
        ...                    energy_J=np.array([1.0]), noise_energy_J=np.array([0.0]),
        ...                    labels=("mode1",))
        >>> w.velocity_rows().tolist()
        [[1.0, 0.0]]
        """
        return self.mode_shapes.T @ np.asarray(self.mass_matrix, dtype=float)


def _modal_terms(weighting, state_labels, n_all):
    """Rows ``(n_w, n_all)`` of the weighted modal velocities (scaled), their names and maxima,
    and the noise columns ``(n_all, n_n)`` with their names."""
    labels = list(state_labels)
    qdot = [i for i, s in enumerate(labels) if s.startswith("qdot_")]
    n_q = weighting.mode_shapes.shape[0]
    if len(qdot) != n_q:
        raise CaseError(
            f"modal weighting: the model has {len(qdot)} qdot_ states, the mode shapes {n_q} rows"
        )
    V = weighting.velocity_rows()
    rows, names, maxima, cols, col_names = [], [], [], [], []
    for k, label in enumerate(weighting.labels):
        if np.isfinite(weighting.energy_J[k]):
            r = np.zeros(n_all)
            r[qdot] = V[k]
            rows.append(r)
            names.append(f"{label}_velocity")
            maxima.append(math.sqrt(2.0 * weighting.energy_J[k]))
        if weighting.noise_energy_J[k] > 0:
            c = np.zeros(n_all)
            c[qdot] = weighting.mode_shapes[:, k] * math.sqrt(2.0 * weighting.noise_energy_J[k])
            cols.append(c)
            col_names.append(f"{label}_noise")
    return rows, names, maxima, cols, col_names


def _with_modal_terms(weighting, state_labels, B, C, D, perf_names, perf_max, inputs):
    """The plant's matrices and signal lists with the modal rows inserted before the two
    aileron rows and the noise columns appended after the gust (:class:`ModalWeighting`)."""
    rows, names, maxima, cols, col_names = _modal_terms(weighting, state_labels, B.shape[0])
    perf_names, inputs = list(perf_names), list(inputs)
    at = C.shape[0] - 2  # before the aileron deflection and rate rows
    if rows:
        C = np.vstack([C[:at], np.array(rows) / np.array(maxima)[:, None], C[at:]])
        D = np.vstack([D[:at], np.zeros((len(rows), D.shape[1])), D[at:]])
        perf_names[-2:-2] = names
        perf_max = np.concatenate([perf_max[:-2], maxima, perf_max[-2:]])
    if cols:
        B = np.hstack([B, np.array(cols).T])
        D = np.hstack([D, np.zeros((D.shape[0], len(cols)))])
        inputs += col_names
    return B, C, D, perf_names, perf_max, inputs


def _padded(Cr, n_all):
    """Rows ``Cr`` widened with zero columns to ``n_all`` states."""
    out = np.zeros((Cr.shape[0], n_all))
    out[:, : Cr.shape[1]] = Cr
    return out


def _sensor_rows(sensors, delayed, sizes, row_of):
    """The sensor rows ``C_y``, ``D_y`` (lists of rows): a delayed sensor reads its delay
    state (the first at state ``first``), another its wing row ``row_of(name) -> (C, D)``;
    ``sizes = (n_all, first, n_inputs)``."""
    n_all, first, n_in = sizes
    Cy, Dy = [], []
    for name in sensors:
        if name in delayed:
            row = np.zeros((1, n_all))
            row[0, first + delayed.index(name)] = 1.0
            Cy.append(row)
            Dy.append(np.zeros((1, n_in)))
        else:
            Cr, Dr = row_of(name)
            Cy.append(_padded(Cr, n_all))
            Dy.append(Dr)
    return Cy, Dy


def _index(labels, name, what):
    labels = list(labels)
    if name not in labels:
        raise CaseError(f"{what} {name!r} is not in the model's {what}s {labels}")
    return labels.index(name)


def _check_plant_arguments(
    sys, sensors, performance_max, max_deflection_rad, max_rate_rad_s, gust_intensity_m2_s
) -> tuple[str, ...]:
    """Validate :func:`design_plant`'s arguments (one-line CaseError); the sensors as a tuple."""
    if not isinstance(sys, ct.StateSpace) or not ct.isdtime(sys, strict=True):
        raise CaseError("sys must be a discrete control.StateSpace (dt > 0)")
    sensors = tuple(sensors)
    if not sensors:
        raise CaseError("sensors is empty; give at least one of " + str(list(ALLOWED_SENSORS)))
    for name in sensors:
        if name not in ALLOWED_SENSORS:
            raise CaseError(f"sensor {name!r} is not allowed; choose from {list(ALLOWED_SENSORS)}")
    if len(set(sensors)) != len(sensors):
        raise CaseError(f"sensors {list(sensors)} repeat a name; give each once")
    for name, value in (
        ("max_deflection_rad", max_deflection_rad),
        ("max_rate_rad_s", max_rate_rad_s),
        ("gust_intensity_m2_s", gust_intensity_m2_s),
    ):
        if not (math.isfinite(value) and value > 0):
            raise CaseError(f"{name} = {value!r}: must be a finite number > 0")
    for name, value in performance_max.items():
        if not (math.isfinite(value) and value > 0):
            raise CaseError(f"performance maximum of {name!r} = {value!r}: must be > 0")
    return sensors


def design_plant(
    sys: ct.StateSpace,
    sensors,
    performance_max: dict,
    *,
    max_deflection_rad: float,
    max_rate_rad_s: float,
    gust_intensity_m2_s: float = 1.0,
    actuator: Actuator | None = None,
    speed_m_s: float = math.nan,
    gust_length_m: float | None = None,
    gust_rms_m_s: float = 1.0,
    modal_weighting: ModalWeighting | None = None,
) -> DesignPlant:
    """Build the design plant of a discrete wing model (see the module notes).

    Why long: the one-surface plant's blocks written out once, in the order of the module
    notes (a model with several surfaces is built by ``_surfaces_plant``).

    Parameters
    ----------
    sys : control.StateSpace
        Discrete wing model with inputs ``aileron_deflection_rad`` and ``gust_velocity_m_s``
        and labelled outputs (``aeroservo.signals`` names). With several surface inputs
        (``<surface>_deflection_rad``, a ``[[control_surfaces]]`` wing) the plant has one
        command per surface (``<surface>_command_rad``, in the model's order), each with its
        own actuator, deflection and rate rows (:attr:`DesignPlant.controls`).
    sensors : sequence of str
        Measured outputs, in the order the controller reads them.
    performance_max : dict
        ``{output name: allowed maximum}`` of the wing's performance outputs (their units,
        e.g. ``{"tip_twist_rad": 0.0175}``); the aileron deflection and rate are appended.
    max_deflection_rad, max_rate_rad_s : float or sequence of float
        Allowed aileron deflection [rad] and rate [rad/s] (Bryson scales); with several
        surfaces one per surface (or one for all).
    gust_intensity_m2_s : float
        Intensity ``W`` of the white gust [m^2/s]: sample variance ``W / dt``.
    actuator : aeroservo.controllers.Actuator or SurfaceActuators, optional
        Default: ideal. Its linear model (first-order hold, as the march) is appended; with
        several surfaces a :class:`~aeroservo.controllers.SurfaceActuators` (the model's
        surfaces, in order) or one ``Actuator`` for all.
    speed_m_s : float
        Speed of the model [m/s]; needed (finite) with ``gust_length_m``.
    gust_length_m : float, optional
        Scale length ``L`` of a Dryden gust filter [m] (see :func:`dryden_filter`): the gust
        input is then unit-intensity white noise shaped to vertical turbulence of RMS
        ``gust_rms_m_s`` at this speed, instead of a white gust (``gust_intensity_m2_s`` is
        not used).
    gust_rms_m_s : float
        RMS ``sigma`` of the Dryden turbulence [m/s].
    modal_weighting : ModalWeighting, optional
        Modal velocity weights (performance outputs before the aileron rows) and modal noise
        (disturbance inputs after the gust) for an LQG (see :class:`ModalWeighting`).

    Returns
    -------
    DesignPlant

    Examples
    --------
    A toy wing (one torsion mode) read by its twist rate:

    >>> import numpy as np
    >>> from aeroservo.design.plant import design_plant, torsion_mode_model
    >>> wing = torsion_mode_model()   # a 20 rad/s torsion mode (aileron, gust in)
    >>> plant = design_plant(wing, ["twist_rate_rad_s"], {"tip_twist_rad": 0.0175},
    ...                      max_deflection_rad=0.17, max_rate_rad_s=1.7)
    >>> plant.performance   # Bryson-scaled: the aileron and its rate appended
    ('tip_twist_rad', 'aileron_deflection_rad', 'actuator_rate_rad_s')
    >>> plant.system.nstates   # the wing's 2 and the actuator's last command
    3
    """
    surfaces = surface_names(sys.input_labels) if isinstance(sys, ct.StateSpace) else []
    if len(surfaces) > 1:
        return _surfaces_plant(
            sys,
            sensors,
            performance_max,
            surfaces,
            (max_deflection_rad, max_rate_rad_s, actuator),
            gust_intensity_m2_s=gust_intensity_m2_s,
            speed_m_s=speed_m_s,
            gust=(gust_length_m, gust_rms_m_s),
            modal_weighting=modal_weighting,
        )
    sensors = _check_plant_arguments(
        sys, sensors, performance_max, max_deflection_rad, max_rate_rad_s, gust_intensity_m2_s
    )
    dt = float(sys.dt)
    shaping = None
    if gust_length_m is not None:
        shaping = dryden_filter(gust_length_m, speed_m_s, dt, gust_rms_m_s)

    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    ia = _index(sys.input_labels, signals.AILERON_DEFLECTION, "input")
    ig = _index(sys.input_labels, signals.GUST_VELOCITY, "input")
    n = A.shape[0]
    # white gust: scaled here; shaped gust: physical here, the filter's input scaled below
    gust_scale = 1.0 if shaping is not None else math.sqrt(gust_intensity_m2_s / dt)
    Ba, Bg = B[:, [ia]], B[:, [ig]] * gust_scale

    def rows(name):
        i = _index(sys.output_labels, name, "output")
        return C[[i]], D[[i], ia : ia + 1], D[[i], ig : ig + 1] * gust_scale

    # ---- actuator: deflection delta_k = Cact xa_k + Dact u_k
    act = (actuator or Actuator()).linear_model(dt, hold="foh")
    Aact, Bact, Cact, Dact = (
        np.atleast_2d(np.asarray(M, dtype=float)) for M in (act.A, act.B, act.C, act.D)
    )
    if act.nstates == 0:
        Aact, Bact, Cact = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0))
    Dact = float(Dact[0, 0])
    na = Aact.shape[0]
    # wing + actuator: states [x, xa]; inputs [u, w]
    A1 = np.block([[A, Ba @ Cact], [np.zeros((na, n)), Aact]])
    B1 = np.block([[Ba * Dact, Bg], [Bact, np.zeros((na, 1))]])

    def wing_row(Cr, Dra, Drg):
        return np.hstack([Cr, Dra @ Cact]), np.hstack([Dra * Dact, Drg])

    delta_C = np.hstack([np.zeros((1, n)), Cact])
    delta_D = np.array([[Dact, 0.0]])
    # previous deflection state p_{k+1} = delta_k (for the backward-difference rate)
    n1 = n + na
    A2 = np.block([[A1, np.zeros((n1, 1))], [delta_C, np.zeros((1, 1))]])
    B2 = np.vstack([B1, delta_D])
    acc = [s for s in sensors if s in DELAYED_SENSORS]
    n2 = n1 + 1
    # one delay state per acceleration sensor
    Ad = np.zeros((n2 + len(acc), n2 + len(acc)))
    Ad[:n2, :n2] = A2
    Bd = np.zeros((n2 + len(acc), 2))
    Bd[:n2] = B2
    for j, name in enumerate(acc):
        Cr, Dr = wing_row(*rows(name))
        Ad[n2 + j, :n1] = Cr
        Bd[n2 + j] = Dr
    n_all = Ad.shape[0]

    def pad(Cr):
        return _padded(Cr, n_all)

    Cy, Dy = _sensor_rows(sensors, acc, (n_all, n2, 2), lambda name: wing_row(*rows(name)))
    perf_names = [*performance_max, signals.AILERON_DEFLECTION, signals.ACTUATOR_RATE]
    perf_max = np.array([*performance_max.values(), max_deflection_rad, max_rate_rad_s])
    Cz, Dz = [], []
    for name in performance_max:
        Cr, Dr = wing_row(*rows(name))
        Cz.append(pad(Cr))
        Dz.append(Dr)
    Cz.append(pad(delta_C))
    Dz.append(delta_D)
    prev = np.zeros((1, n_all))
    prev[0, n1] = 1.0
    Cz.append((pad(delta_C) - prev) / dt)
    Dz.append(delta_D / dt)
    Cz = np.vstack(Cz) / perf_max[:, None]
    Dz = np.vstack(Dz) / perf_max[:, None]
    states = [
        *list(sys.state_labels),
        *([signals.ACTUATOR_DEFLECTION] if na else []),
        "previous_deflection_rad",
        *[f"delayed_{s}" for s in acc],
    ]
    Call, Dall = np.vstack([*Cy, Cz]), np.vstack([*Dy, Dz])
    if shaping is not None:
        Ad, Bd, Call, Dall = _append_gust_filter(Ad, Bd, Call, Dall, shaping, dt)
        states += [f"gust_filter_{i}" for i in range(shaping.nstates)]
        gust_scale = math.sqrt(1.0 / dt)
    inputs = [signals.AILERON_COMMAND, signals.GUST_VELOCITY]
    if modal_weighting is not None:
        Bd, Call, Dall, perf_names, perf_max, inputs = _with_modal_terms(
            modal_weighting, sys.state_labels, Bd, Call, Dall, perf_names, perf_max, inputs
        )
    labels = (inputs, [*sensors, *[f"{p}_scaled" for p in perf_names]], states)
    gust = (shaping, gust_length_m, gust_rms_m_s, gust_scale)
    return _assembled(
        (Ad, Bd, Call, Dall, dt),
        labels,
        gust,
        sensors,
        perf_names,
        perf_max,
        speed_m_s=float(speed_m_s),
        n_wing_states=n,
    )


def _assembled(matrices, labels, gust, sensors, perf_names, perf_max, **fields) -> DesignPlant:
    """The :class:`DesignPlant` of assembled matrices ``(A, B, C, D, dt)``, their labels
    ``(inputs, outputs, states)``, the gust ``(filter, length, rms, scale)``."""
    inputs, outputs, states = labels
    system = ct.ss(*matrices, inputs=inputs, outputs=outputs, states=states)
    system.name = "design_plant"
    shaping, length_m, rms_m_s, scale = gust
    return DesignPlant(
        system=system,
        sensors=sensors,
        performance=tuple(perf_names),
        performance_max=perf_max,
        gust_scale=scale,
        gust_filter=None
        if shaping is None
        else {"kind": "dryden", "length_m": float(length_m), "rms_m_s": rms_m_s},
        **fields,
    )


def surface_names(inputs) -> list[str]:
    """The control surfaces of a model's inputs (``<surface>_deflection_rad``), in order.

    Examples
    --------
    >>> from aeroservo.design.plant import surface_names
    >>> surface_names(["flap_deflection_rad", "aileron_deflection_rad", "gust_velocity_m_s"])
    ['flap', 'aileron']
    """
    tail = "_deflection_rad"
    return [str(n)[: -len(tail)] for n in inputs if str(n).endswith(tail)]


def _per_surface(value, surfaces, name) -> tuple[float, ...]:
    """One limit per surface from a number (the same for all) or a sequence."""
    values = [value] * len(surfaces) if np.ndim(value) == 0 else list(value)
    if len(values) != len(surfaces):
        raise CaseError(
            f"{name} = {value!r}: one value per surface {surfaces} (or one number) is required"
        )
    return tuple(float(v) for v in values)


def _surface_actuators(actuator, surfaces) -> list:
    if actuator is None or isinstance(actuator, Actuator):
        return [actuator] * len(surfaces)
    names = list(getattr(actuator, "names", ()))
    if names != list(surfaces):
        raise CaseError(
            f"actuator: surfaces {names}; allowed: the model's {list(surfaces)}, in order"
        )
    return list(actuator.actuators)


def _actuator_blocks(actuators, dt):
    """Block-diagonal ``(A, B, C, D)`` of the surfaces' actuators (first-order hold, as the
    march): command ``u`` (n_u,) to deflection ``delta = C xa + D u``."""
    blocks = []
    for act in actuators:
        lin = (act or Actuator()).linear_model(dt, hold="foh")
        if lin.nstates == 0:
            blocks.append((np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), lin.D))
        else:
            blocks.append((lin.A, lin.B, lin.C, lin.D))
    return tuple(
        scipy.linalg.block_diag(*[np.atleast_2d(np.asarray(b[i], dtype=float)) for b in blocks])
        for i in range(4)
    )


def _surfaces_plant(
    sys,
    sensors,
    performance_max,
    surfaces,
    limits,
    *,
    gust_intensity_m2_s,
    speed_m_s,
    gust,
    modal_weighting,
) -> DesignPlant:
    """:func:`design_plant` of a model with several surface inputs: one command per surface,
    each surface's actuator, previous-deflection state, deflection and rate rows
    (``limits``: design_plant's deflection and rate limits and actuator, ``gust``: its
    Dryden length and RMS)."""
    max_deflection_rad = _per_surface(limits[0], surfaces, "max_deflection_rad")
    max_rate_rad_s = _per_surface(limits[1], surfaces, "max_rate_rad_s")
    actuators = _surface_actuators(limits[2], surfaces)
    gust_length_m, gust_rms_m_s = gust
    for defl, rate in zip(max_deflection_rad, max_rate_rad_s, strict=True):
        sensors = _check_plant_arguments(
            sys, sensors, performance_max, defl, rate, gust_intensity_m2_s
        )
    if modal_weighting is not None:
        raise CaseError(
            f"modal_weighting with the {len(surfaces)} surfaces {surfaces}: allowed with one "
            "surface (the LQG design plant is single-input)"
        )
    dt, n_u = float(sys.dt), len(surfaces)
    shaping = None
    if gust_length_m is not None:
        shaping = dryden_filter(gust_length_m, speed_m_s, dt, gust_rms_m_s)
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    iu = [_index(sys.input_labels, f"{s}_deflection_rad", "input") for s in surfaces]
    ig = _index(sys.input_labels, signals.GUST_VELOCITY, "input")
    n = A.shape[0]
    gust_scale = 1.0 if shaping is not None else math.sqrt(gust_intensity_m2_s / dt)
    Bb, Bg = B[:, iu], B[:, [ig]] * gust_scale
    Aa, Ba, Ca, Da = _actuator_blocks(actuators, dt)
    na = Aa.shape[0]
    n1 = n + na
    # wing + actuators: states [x, xa]; inputs [u (n_u), w]
    A1 = np.block([[A, Bb @ Ca], [np.zeros((na, n)), Aa]])
    B1 = np.block([[Bb @ Da, Bg], [Ba, np.zeros((na, 1))]])

    def wing_row(name):
        i = _index(sys.output_labels, name, "output")
        Db = D[[i]][:, iu]
        return np.hstack([C[[i]], Db @ Ca]), np.hstack([Db @ Da, D[[i], ig : ig + 1] * gust_scale])

    # deflections delta = [0, Ca] [x, xa] + [Da, 0] [u, w]; previous deflections p+ = delta
    delta_C = np.hstack([np.zeros((n_u, n)), Ca])
    delta_D = np.hstack([Da, np.zeros((n_u, 1))])
    acc = [s for s in sensors if s in DELAYED_SENSORS]
    n2 = n1 + n_u
    n_all = n2 + len(acc)
    Ad = np.zeros((n_all, n_all))
    Bd = np.zeros((n_all, n_u + 1))
    Ad[:n1, :n1], Bd[:n1] = A1, B1
    Ad[n1:n2, :n1], Bd[n1:n2] = delta_C, delta_D
    for j, name in enumerate(acc):  # one delay state per delayed sensor
        Ad[n2 + j, :n1], Bd[n2 + j] = wing_row(name)

    def pad(Cr):
        return _padded(Cr, n_all)

    Cy, Dy = _sensor_rows(sensors, acc, (n_all, n2, n_u + 1), wing_row)
    perf_names, perf_max = list(performance_max), list(performance_max.values())
    Cz, Dz = [], []
    for name in performance_max:
        Cr, Dr = wing_row(name)
        Cz.append(pad(Cr))
        Dz.append(Dr)
    for k, surface in enumerate(surfaces):
        prev = np.zeros((1, n_all))
        prev[0, n1 + k] = 1.0
        Cz += [pad(delta_C[[k]]), (pad(delta_C[[k]]) - prev) / dt]
        Dz += [delta_D[[k]], delta_D[[k]] / dt]
        perf_names += [f"{surface}_deflection_rad", f"{surface}_rate_rad_s"]
        perf_max += [max_deflection_rad[k], max_rate_rad_s[k]]
    perf_max = np.array(perf_max, dtype=float)
    Cz = np.vstack(Cz) / perf_max[:, None]
    Dz = np.vstack(Dz) / perf_max[:, None]
    states = [
        *list(sys.state_labels),
        *[f"actuator_{i}" for i in range(na)],
        *[f"previous_{s}_deflection_rad" for s in surfaces],
        *[f"delayed_{s}" for s in acc],
    ]
    Call, Dall = np.vstack([*Cy, Cz]), np.vstack([*Dy, Dz])
    if shaping is not None:
        Ad, Bd, Call, Dall = _append_gust_filter(Ad, Bd, Call, Dall, shaping, dt, n_u=n_u)
        states += [f"gust_filter_{i}" for i in range(shaping.nstates)]
        gust_scale = math.sqrt(1.0 / dt)
    controls = tuple(f"{s}_command_rad" for s in surfaces)
    labels = (
        [*controls, signals.GUST_VELOCITY],
        [*sensors, *[f"{p}_scaled" for p in perf_names]],
        states,
    )
    gust = (shaping, gust_length_m, gust_rms_m_s, gust_scale)
    return _assembled(
        (Ad, Bd, Call, Dall, dt),
        labels,
        gust,
        sensors,
        perf_names,
        perf_max,
        speed_m_s=float(speed_m_s),
        n_wing_states=n,
        controls=controls,
    )


def dryden_filter(length_m: float, speed_m_s: float, dt_s: float, rms_m_s: float = 1.0):
    r"""Discrete Dryden filter of vertical turbulence (zero-order hold of the continuous one).

    .. math::

        H(s) = \sigma \sqrt{\tau} \, \frac{1 + \sqrt{3}\, \tau s}{(1 + \tau s)^2},
        \qquad \tau = L / V,

    driven by unit-intensity white noise, has the one-sided Dryden spectrum
    ``Phi(omega) = sigma^2 L/(pi V) (1 + 3 (L omega/V)^2) / (1 + (L omega/V)^2)^2`` [m^2/s]
    (variance ``sigma^2``). In discrete time the noise is a sample sequence of variance
    ``1 / dt`` held over each step; the variance of the output then differs from ``sigma^2``
    by ``O((dt / tau)^2)``.

    Parameters
    ----------
    length_m, speed_m_s, dt_s, rms_m_s : float
        ``L`` [m], ``V`` [m/s], the step [s], ``sigma`` [m/s]; all finite and > 0.

    Returns
    -------
    control.StateSpace
        Discrete, 2 states, input the white noise, output the gust velocity [m/s].

    Examples
    --------
    >>> from aeroservo.design.plant import dryden_filter
    >>> gust = dryden_filter(100.0, 80.0, 0.005)   # L = 100 m at 80 m/s
    >>> gust.nstates, gust.dt
    (2, 0.005)
    """
    for name, value in (
        ("gust_length_m", length_m),
        ("speed_m_s", speed_m_s),
        ("dt_s", dt_s),
        ("gust_rms_m_s", rms_m_s),
    ):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise CaseError(f"{name} = {value!r}: must be a finite number > 0 (Dryden filter)")
    tau = length_m / speed_m_s
    gain = rms_m_s * math.sqrt(tau)
    cont = ct.tf([gain * math.sqrt(3.0) * tau, gain], [tau * tau, 2.0 * tau, 1.0])
    return ct.c2d(ct.ss(cont), dt_s, "zoh")


def _append_gust_filter(A, B, C, D, shaping, dt, n_u=1):
    """States ``[x, x_f]``: the filter's output drives the plant's (physical) gust column
    (after the ``n_u`` control columns); the new gust input is the filter's white noise,
    scaled to unit intensity."""
    Af, Bf, Cf, Df = (
        np.atleast_2d(np.asarray(M, dtype=float))
        for M in (shaping.A, shaping.B, shaping.C, shaping.D)
    )
    scale = math.sqrt(1.0 / dt)
    Bf, Df = Bf * scale, Df * scale
    n, nf = A.shape[0], Af.shape[0]
    bg, dg = B[:, n_u : n_u + 1], D[:, n_u : n_u + 1]
    A2 = np.block([[A, bg @ Cf], [np.zeros((nf, n)), Af]])
    B2 = np.block([[B[:, :n_u], bg @ Df], [np.zeros((nf, n_u)), Bf]])
    C2 = np.hstack([C, dg @ Cf])
    D2 = np.hstack([D[:, :n_u], dg @ Df])
    return A2, B2, C2, D2


def torsion_mode_model(dt_s: float = 0.005) -> ct.StateSpace:
    """A one-mode wing-section model for examples and tests: a 20 rad/s torsion mode.

    ``theta'' + 1.2 theta' + 400 theta = -3 delta + 0.5 w`` (natural frequency 20 rad/s,
    damping ratio 0.03; ``delta`` the aileron [rad], ``w`` the gust velocity [m/s]), sampled
    with a zero-order hold, with the names the design chain expects of a wing's model.

    Parameters
    ----------
    dt_s : float
        Sample time [s].

    Returns
    -------
    control.StateSpace
        Discrete, 2 states; inputs ``aileron_deflection_rad``, ``gust_velocity_m_s``; outputs
        ``twist_rate_rad_s``, ``tip_twist_rad``.

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_model
    >>> wing = torsion_mode_model()
    >>> s = np.log(wing.poles()) / wing.dt     # back to continuous poles [1/s]
    >>> round(float(abs(s[0])), 6), round(float(-s[0].real / abs(s[0])), 6)
    (20.0, 0.03)
    """
    continuous = ct.ss(
        [[0.0, 1.0], [-400.0, -1.2]],
        [[0.0, 0.0], [-3.0, 0.5]],
        [[0.0, 1.0], [1.0, 0.0]],
        0.0,
        inputs=[signals.AILERON_DEFLECTION, signals.GUST_VELOCITY],
        outputs=[signals.TWIST_RATE, signals.TIP_TWIST],
    )
    return ct.sample_system(continuous, dt_s)


def torsion_mode_plant(dt_s: float = 0.005) -> DesignPlant:
    """The design plant of :func:`torsion_mode_model` for examples and tests.

    The twist rate fed back, the tip twist weighted at 1 deg (0.0175 rad), the aileron limited
    to 0.17 rad and 1.7 rad/s (:func:`design_plant`).

    Examples
    --------
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()
    >>> plant.sensors, plant.system.nstates
    (('twist_rate_rad_s',), 3)
    """
    return design_plant(
        torsion_mode_model(dt_s),
        [signals.TWIST_RATE],
        {signals.TIP_TWIST: 0.0175},
        max_deflection_rad=0.17,
        max_rate_rad_s=1.7,
    )
