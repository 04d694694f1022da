"""The coupled aeroelastic state equation: modal structure + unsteady vortex lattice.

State vector ``y = [q, qdot]`` (generalised coordinates of :class:`ModalModel`, bending in m,
torsion in rad), and, with a first-order actuator, ``beta`` appended. The right-hand side
solves the vortex lattice on the wing deformed to the state (thesis section 4.5):

    M qddot + D qdot + f_int(q) = Q_aero(q, qdot, beta, betadot; wake) + Q_gravity

The wake is not part of ``y``: it is convected once per accepted step with the solution at
that step (thesis Fig. 4.2), and every right-hand-side evaluation inside a step sees the same
wake.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aeroservo.aero import UVLM, AeroOptions, Planform, case_panel_chord_m, surface_kinematics
from aeroservo.aero.wake_far_field import kernel_summary
from aeroservo.errors import CaseError
from aeroservo.structure import build_modal_model

__all__ = [
    "AUTO_STEP_OMEGA_DT",
    "AeroelasticSystem",
    "SENSOR_STATION_FRAC",
    "TimeStep",
    "choose_time_step",
    "time_step_for_case",
    "wake_kernel_for_case",
]

#: Span station of the sensors (accelerometers/rate gyros) as a fraction of the semi-span;
#: thesis eq. 5.1 feeds back the motion at 0.95 L.
SENSOR_STATION_FRAC = 0.95

#: omega_max * dt of the automatic step where the structure limits it: 0.9 of Hamming's
#: limit with 4 corrector passes (1.296, coupled.march.HAMMING_OMEGA_DT_LIMIT), inside the
#: 0.95 margin the march's automatic pass count keeps, so the march takes 4 passes.
AUTO_STEP_OMEGA_DT = 0.9 * 1.296


@dataclass(frozen=True)
class TimeStep:
    """The time step of a system and why it was chosen.

    Attributes
    ----------
    dt_s : float
        Time step [s].
    rule : {"aerodynamic", "hamming", "panel_chords", "explicit"}
        Which limit set it.
    reason : str
        One line for users (printed by the CLI, stored in results).
    panel_chords : float
        Bound-panel chords of travel per step, ``V dt / (c / n_chord)`` [-].
    omega_dt : float
        Highest in-vacuo structural frequency times the step [-].
    """

    dt_s: float
    rule: str
    reason: str
    panel_chords: float
    omega_dt: float

    def to_json(self) -> dict:
        return {
            "dt_s": self.dt_s,
            "rule": self.rule,
            "reason": self.reason,
            "panel_chords_per_step": self.panel_chords,
            "omega_max_dt": self.omega_dt,
        }


def choose_time_step(case, speed_m_s: float, omega_max_rad_s: float) -> TimeStep:
    """The march's (and the linear models') time step for a case at a speed.

    ``discretisation.time_step_s`` when given; else with ``time_step_rule = "panel_chords"``
    exactly ``time_step_panel_chords`` panel chords of travel (the thesis); else ("auto")
    the largest step that meets both the aerodynamic resolution (at most
    ``time_step_panel_chords`` panel chords of travel, so the wake is resolved like the
    bound lattice) and Hamming's stability limit of the highest retained structural mode
    with margin, ``omega_max dt <= AUTO_STEP_OMEGA_DT``.

    Parameters
    ----------
    case : WingCase
        Its ``discretisation`` (the rule, an explicit step) and lattice (the panel chord).
    speed_m_s : float
        Freestream speed: one panel chord of travel takes ``panel_chord / speed_m_s`` [m/s].
    omega_max_rad_s : float
        Highest in-vacuo natural frequency of the modal model [rad/s].

    Returns
    -------
    TimeStep
    """
    d = case.discretisation
    panel = case_panel_chord_m(case)
    aero_dt = d.time_step_panel_chords * panel / speed_m_s
    explicit = getattr(d, "time_step_s", None)
    rule_key = getattr(d, "time_step_rule", "panel_chords")
    if explicit is not None:
        dt, rule = float(explicit), "explicit"
        reason = f"explicit: discretisation.time_step_s = {dt:.6g} s"
    elif rule_key == "panel_chords" or omega_max_rad_s * aero_dt <= AUTO_STEP_OMEGA_DT:
        dt = aero_dt
        rule = "panel_chords" if rule_key == "panel_chords" else "aerodynamic"
        what = (
            "time_step_rule = panel_chords" if rule == "panel_chords" else "aerodynamic resolution"
        )
        reason = (
            f"{what}: {d.time_step_panel_chords:g} panel chord(s) of travel per step "
            f"({panel:.4g} m at {speed_m_s:g} m/s)"
        )
    else:
        dt = AUTO_STEP_OMEGA_DT / omega_max_rad_s
        rule = "hamming"
        reason = (
            f"Hamming stability of the highest mode ({omega_max_rad_s:.1f} rad/s): "
            f"omega*dt = {AUTO_STEP_OMEGA_DT:.4f} (0.9 x the 4-pass limit 1.296); the "
            f"aerodynamic resolution alone would allow {aero_dt * 1e3:.3f} ms"
        )
    return TimeStep(
        dt_s=dt,
        rule=rule,
        reason=reason,
        panel_chords=dt * speed_m_s / panel,
        omega_dt=omega_max_rad_s * dt,
    )


def _check_positive(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise CaseError(f"{name} = {value!r}: must be a finite number > 0")
    return float(value)


def _check_finite(name: str, value: float) -> float:
    if not (isinstance(value, (int, float)) and math.isfinite(value)):
        raise CaseError(f"{name} = {value!r}: must be a finite number")
    return float(value)


@dataclass(frozen=True)
class StationShapes:
    """Mode shapes (and slopes) evaluated once at a set of span stations."""

    y_m: np.ndarray  # (n_y,)
    bending: np.ndarray  # (n_y, n_bending)
    bending_slope: np.ndarray  # (n_y, n_bending)
    torsion: np.ndarray  # (n_y, n_torsion)

    def deflection(self, q_b: np.ndarray) -> np.ndarray:
        return self.bending @ q_b

    def twist(self, q_t: np.ndarray) -> np.ndarray:
        return self.torsion @ q_t


def time_step_for_case(case, speed_m_s: float) -> TimeStep:
    """:func:`choose_time_step` with the case's own modal model (what a system would use)."""
    model = build_modal_model(case)
    return choose_time_step(
        case,
        _check_positive("speed_m_s", speed_m_s),
        float(np.max(model.natural_frequencies_rad_s)),
    )


def wake_kernel_for_case(case, speed_m_s: float) -> dict:
    """The kernel that convects the wake of a system of this case at this speed.

    The case's ``aero.wake_far_field_opening_angle`` resolved for the wake's full size, which
    depends on the speed through the time step (:func:`time_step_for_case`).

    Returns
    -------
    dict
        :func:`aeroservo.aero.wake_far_field.kernel_summary` of ``UVLM.far_field``.
    """
    uvlm = UVLM(
        Planform.from_case(case),
        speed_m_s=_check_positive("speed_m_s", speed_m_s),
        alpha_rad=0.0,
        air_density_kg_m3=case.flight.air_density_kg_m3,
        dt_s=time_step_for_case(case, speed_m_s).dt_s,
        options=AeroOptions.from_case(case),
    )
    return kernel_summary(uvlm.far_field)


class AeroelasticSystem:
    """The wing of a case at one flight condition, as one dynamical system.

    Parameters
    ----------
    case : WingCase
        Validated case.
    speed_m_s : float
        Freestream speed [m/s].
    alpha_rad : float
        Angle of attack of the wing root chord [rad].
    gust : object, optional
        Gust field with ``vertical_velocity_m_s(x_m, t_s)`` (see :mod:`aeroservo.aero.gusts`).
    curvature : {"linear", "nonlinear"}, optional
        Overrides ``case.structure.curvature``.
    """

    def __init__(self, case, *, speed_m_s: float, alpha_rad: float, gust=None, curvature=None):
        self.speed_m_s = _check_positive("speed_m_s", speed_m_s)
        self.alpha_rad = _check_finite("alpha_rad", alpha_rad)
        if curvature is not None and curvature != case.structure.curvature:
            from aeroservo.config import with_overrides

            case = with_overrides(case, [f"structure.curvature={curvature}"])
        self.case = case
        self.gust = gust
        self.model = build_modal_model(case)
        self.planform = Planform.from_case(case)
        self.panel_chord_m = case_panel_chord_m(case)
        self.time_step = choose_time_step(
            case, self.speed_m_s, float(np.max(self.model.natural_frequencies_rad_s))
        )
        self.dt_s = self.time_step.dt_s
        self.uvlm = UVLM(
            self.planform,
            speed_m_s=self.speed_m_s,
            alpha_rad=self.alpha_rad,
            air_density_kg_m3=case.flight.air_density_kg_m3,
            dt_s=self.dt_s,
            options=AeroOptions.from_case(case),
            gust=gust,
        )
        self.n_bending = self.model.n_bending
        self.n_q = self.model.n_q
        self.stations = self._shapes_at(np.asarray(self.planform.span_stations_m, dtype=float))
        self.strip_y_m = np.asarray(self.planform.strip_centres_m, dtype=float)
        self.strip_width_m = np.asarray(self.planform.strip_widths_m, dtype=float)
        self.sensor_station_m = SENSOR_STATION_FRAC * case.geometry.semispan_m
        self.sensor = self._shapes_at(np.array([self.sensor_station_m]))
        self.tip = self._shapes_at(np.array([case.geometry.semispan_m]))
        self._mass_lu = np.linalg.inv(self.model.mass_matrix)
        self.gravity_force = self.model.gravity_force()  # (n_q,) [N or N m]
        self._damping = self.model.damping_matrix
        self._quad_y = np.asarray(self.model.quadrature_y_m, dtype=float)
        self._quad_w = np.asarray(self.model.quadrature_weight_m, dtype=float)
        self._quad_mass = case.section_property("mass_per_length_kg_m", self._quad_y)
        self._quad_cg = case.section_property("cg_offset_m", self._quad_y)
        self._quad_bending = self.model.bending_shapes(self._quad_y)
        self._quad_torsion = self.model.torsion_shapes(self._quad_y)
        self._g = case.flight.effective_gravity_m_s2

    # ------------------------------------------------------------------ shapes and maps
    def _shapes_at(self, y_m: np.ndarray) -> StationShapes:
        return StationShapes(
            y_m=y_m,
            bending=self.model.bending_shapes(y_m),
            bending_slope=self.model.bending_shapes(y_m, derivative=1),
            torsion=self.model.torsion_shapes(y_m),
        )

    def split(self, q_all: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Bending and torsion parts of a generalised vector."""
        return q_all[: self.n_bending], q_all[self.n_bending :]

    def kinematics(self, q, qdot, beta_rad=0.0, betadot_rad_s=0.0):
        """Deformed lattice kinematics for the structural state.

        ``beta_rad``, ``betadot_rad_s``: the control-surface deflection and rate, a float
        with one surface, one value per surface (the planform's order) with several.
        """
        qb, qt = self.split(q)
        qbd, qtd = self.split(qdot)
        st = self.stations
        return surface_kinematics(
            self.planform,
            st.deflection(qb),
            st.twist(qt),
            st.deflection(qbd),
            st.twist(qtd),
            beta_rad=beta_rad,
            betadot_rad_s=betadot_rad_s,
        )

    # ------------------------------------------------------------------ forces
    def generalised_aero_force(self, q: np.ndarray, solution) -> np.ndarray:
        """Generalised aerodynamic force of a UVLM solution at state ``q`` (n_q,) [N or N m]."""
        loads = solution.loads
        return self.model.generalised_aero_force(
            q, self.strip_y_m, self.strip_width_m, loads.force_z_N_per_m, loads.moment_ea_N
        )

    def accelerations(self, q: np.ndarray, qdot: np.ndarray, solution) -> np.ndarray:
        """Generalised accelerations from the equation of motion (n_q,)."""
        force = (
            self.generalised_aero_force(q, solution)
            + self.gravity_force
            - self.model.internal_force(q)
            - self._damping @ qdot
        )
        return self._mass_lu @ force

    def static_residual(self, q: np.ndarray, solution) -> np.ndarray:
        """Q_aero + Q_g - f_int(q) for a steady solution (zero at equilibrium)."""
        return (
            self.generalised_aero_force(q, solution)
            + self.gravity_force
            - self.model.internal_force(q)
        )

    # ------------------------------------------------------------------ outputs
    def tip_bending_m(self, q: np.ndarray) -> float:
        return float(self.tip.deflection(self.split(q)[0])[0])

    def tip_twist_rad(self, q: np.ndarray) -> float:
        return float(self.tip.twist(self.split(q)[1])[0])

    def sensor_outputs(self, q, qdot, qddot) -> dict[str, float]:
        """Bending and twist motion at the sensor station (0.95 L)."""
        s = self.sensor
        qb, qt = self.split(q)
        qbd, qtd = self.split(qdot)
        qbdd, qtdd = self.split(qddot)
        return {
            "bending_m": float(s.deflection(qb)[0]),
            "twist_rad": float(s.twist(qt)[0]),
            "bending_velocity_m_s": float(s.deflection(qbd)[0]),
            "twist_rate_rad_s": float(s.twist(qtd)[0]),
            "bending_acceleration_m_s2": float(s.deflection(qbdd)[0]),
            "twist_acceleration_rad_s2": float(s.twist(qtdd)[0]),
        }

    def root_bending_moment_N_m(
        self, q: np.ndarray, qddot: np.ndarray | None = None, solution=None
    ) -> float:
        """Root bending moment [N m], positive tip up.

        With a ``solution`` (and the accelerations ``qddot``) it is the force summation
        ``sum_k y_k w_k F_k - int y m (g + a(y)) dy`` over the strips and the structural
        quadrature, where ``a`` is the vertical acceleration of the section's centre of
        gravity; this converges with the modes like the loads do. Without it, the modal
        curvature moment EI v''(0), which converges more slowly (docs/structure.md).
        """
        if solution is None:
            return float(np.asarray(self.model.bending_moment(q, 0.0)).ravel()[0])
        y, w = self._quad_y, self._quad_w
        aero = float(np.sum(self.strip_y_m * self.strip_width_m * solution.loads.force_z_N_per_m))
        accel = np.zeros_like(y)
        if qddot is not None:
            qb, qt = self.split(qddot)
            accel = self._quad_bending @ qb - self._quad_cg * (self._quad_torsion @ qt)
        inertia = float(np.sum(y * w * self._quad_mass * (self._g + accel)))
        return aero - inertia

    def root_moment_inertia_rows(self) -> tuple[np.ndarray, np.ndarray]:
        """Root bending moment of the sections' inertia per unit generalised acceleration.

        Returns ``(per_bending, per_torsion)``, shapes (n_bending,) and (n_torsion,) [N m per
        m/s^2 or per rad/s^2]: the inertia part of :meth:`root_bending_moment_N_m` is
        ``-(per_bending @ qddot_b + per_torsion @ qddot_t)`` (plus the weight).
        """
        y, w, m = self._quad_y, self._quad_w, self._quad_mass
        per_bending = (y * w * m) @ self._quad_bending
        per_torsion = -(y * w * m * self._quad_cg) @ self._quad_torsion
        return per_bending, per_torsion

    def total_lift_N(self, solution) -> float:
        loads = solution.loads
        return float(np.sum(loads.lift_N_per_m * self.strip_width_m))
