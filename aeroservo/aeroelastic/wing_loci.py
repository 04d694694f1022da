r"""Root loci of the wing under the thesis's velocity feedback, from a case (thesis 5.4).

The law of thesis eq. 5.1, ``beta = k (G1 vdot + G2 phidot)`` at 0.95 L, closes the loop on
the finite-difference linear model (:func:`aeroservo.linear.linearize`):

- :func:`wing_gain_locus`: the scale ``k`` runs over a grid at one speed. The locus is
  computed on a balanced truncation of the aileron -> (vdot, phidot) channel (the only
  channel the loop sees; the a-priori error bound is reported) and checked at the largest
  scale against the eigenvalues of the full closed loop.
- :func:`wing_speed_locus`: the speed runs over a grid with the gains fixed (``k = 1``), a
  closed-loop flutter sweep of the law.

The structural (aeroelastic) branches are chosen on the full model by their eigenvector share
(:func:`aeroservo.aeroelastic.velocity_locus.structural_mode_mask`). Plots of both results
are :func:`aeroservo.figures.plot_wing_gain_locus` and
:func:`aeroservo.figures.plot_wing_speed_locus`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from aeroservo.aero import case_panel_chord_m
from aeroservo.aeroelastic.velocity_locus import (
    circulation_scale_m2_s,
    structural_mode_mask,
    velocity_feedback_locus,
    velocity_feedback_plant,
)
from aeroservo.errors import ArgumentError
from aeroservo.lti.rootlocus import RootLocus, closed_loop_matrix
from aeroservo.lti.tracking import EigenBranches, track_eigenvalues

__all__ = [
    "REDUCTION_HANKEL_TOL",
    "WingGainLocus",
    "WingSpeedLocus",
    "wing_gain_locus",
    "wing_speed_locus",
]

#: Relative Hankel-value threshold of the balanced truncation before the gain locus: the
#: discarded tail then bounds the H-inf error of the channel at ~1e-6 of its Hankel norm
#: (luton1991, 100 m/s: 39 of 271 states on the coarse mesh), far below the loop gains used.
REDUCTION_HANKEL_TOL = 1e-6


@dataclasses.dataclass(frozen=True)
class WingGainLocus:
    """Gain-scale root locus of the velocity feedback at one speed (:func:`wing_gain_locus`)."""

    #: Name of the wing case the locus was computed for.
    case_name: str
    #: Speed of the operating point [m/s].
    speed_m_s: float
    #: Angle of attack of the operating point [rad].
    alpha_rad: float
    #: ``(G1, G2)`` as given, in ``gain_convention``.
    gains: tuple[float, float]
    #: ``"si"``, ``"thesis"`` or ``"thesis-deg"`` (:mod:`aeroservo.controllers.laws`).
    gain_convention: str
    #: First-order actuator lag [s]; 0 = ideal.
    actuator_time_constant_s: float
    #: ``G1`` in SI [rad/(m/s)].
    g1_rad_per_m_s: float
    #: ``G2`` in SI [s].
    g2_s: float
    #: Sample time of the model (one UVLM step) [s].
    dt_s: float
    #: States of the full channel.
    n_states_full: int
    #: States of the (reduced) model the locus was computed on.
    n_states_locus: int
    #: A-priori H-inf bound of the truncation (0 without reduction) [-].
    reduction_error_bound: float
    #: Largest relative distance of a tracked eigenvalue at the largest scale from the
    #: eigenvalues of the full closed loop [-].
    full_model_check_rel: float
    #: The tracked structural branches (``locus.scales`` = the grid of ``k``).
    locus: RootLocus
    #: In-vacuo coupled frequencies of the wing (the figure's window), shape (n_q,) [rad/s].
    natural_frequencies_rad_s: np.ndarray

    @property
    def branches(self) -> EigenBranches:
        """The tracked closed-loop branches (``parameter`` = scales)."""
        return self.locus.branches

    def branch_table(self) -> list[dict]:
        """One dict per branch: open-loop frequency/damping and their values along ``k``."""
        b = self.branches
        freq, zeta, s = b.frequency_rad_s, b.damping_ratio, b.continuous_eigenvalues
        return [
            {
                "open_loop_frequency_rad_s": float(freq[0, i]),
                "open_loop_damping_ratio": float(zeta[0, i]),
                "frequency_rad_s": freq[:, i].tolist(),
                "damping_ratio": zeta[:, i].tolist(),
                "growth_rate_1_s": s[:, i].real.tolist(),
            }
            for i in range(b.n_branches)
        ]

    def to_dict(self) -> dict:
        """Plain values (the keys of ``aeroservo rootlocus --speed ... --json`` but
        ``alpha_deg`` and ``out``, which belong to the command)."""
        zeta = self.branches.damping_ratio
        locus = self.locus
        return {
            "case": self.case_name,
            "speed_m_s": self.speed_m_s,
            "gains": list(self.gains),
            "gain_convention": self.gain_convention,
            "actuator_time_constant_s": self.actuator_time_constant_s,
            "g1_rad_per_m_s": self.g1_rad_per_m_s,
            "g2_s": self.g2_s,
            "dt_s": self.dt_s,
            "n_states_full": self.n_states_full,
            "n_states_locus": self.n_states_locus,
            "reduction_error_bound": self.reduction_error_bound,
            "full_model_check_rel": self.full_model_check_rel,
            "scale": np.asarray(locus.scales).tolist(),
            "branches": self.branch_table(),
            "min_damping_ratio": np.min(zeta, axis=1).tolist(),
            "stable": locus.stable.tolist(),
            "stabilising_scale_range": [list(iv) for iv in locus.stable_intervals],
            "stability_changes": [{"scale": c.scale, "becomes": c.becomes} for c in locus.changes],
        }


@dataclasses.dataclass(frozen=True)
class WingSpeedLocus:
    """Closed-loop eigenvalues against speed with fixed gains (:func:`wing_speed_locus`).

    Attributes
    ----------
    case_name : str
    speeds_m_s : ndarray, shape (n_speeds,)
        [m/s].
    alpha_rad : float
        Root angle of attack at every speed [rad].
    gains, gain_convention, actuator_time_constant_s
        As :class:`WingGainLocus`.
    si_gains : list of (float, float)
        ``(G1 [rad/(m/s)], G2 [s])`` per speed (the thesis conventions scale with speed).
    dt_s : list of float
        Sample time of each speed's model [s].
    branches : EigenBranches
        Structural branches tracked in the s-plane (``parameter`` = speeds).
    natural_frequencies_rad_s : ndarray, shape (n_q,)
        In-vacuo coupled frequencies [rad/s].
    """

    case_name: str
    speeds_m_s: np.ndarray
    alpha_rad: float
    gains: tuple[float, float]
    gain_convention: str
    actuator_time_constant_s: float
    si_gains: list
    dt_s: list
    branches: EigenBranches
    natural_frequencies_rad_s: np.ndarray

    @property
    def first_unstable_speed_m_s(self) -> float | None:
        """Lowest speed at which a branch's growth rate crosses zero [m/s]; None if none."""
        flutter = self.branches.first_instability("growth_rate")
        return None if flutter is None else flutter[0]

    def to_dict(self) -> dict:
        """Plain values (the keys of ``aeroservo rootlocus --speeds ... --json`` but
        ``alpha_deg`` and ``out``)."""
        b = self.branches
        zeta, growth = b.damping_ratio, b.growth_rate_1_s
        return {
            "case": self.case_name,
            "speeds_m_s": np.asarray(self.speeds_m_s).tolist(),
            "gains": list(self.gains),
            "gain_convention": self.gain_convention,
            "actuator_time_constant_s": self.actuator_time_constant_s,
            "si_gains": [list(g) for g in self.si_gains],
            "dt_s": list(self.dt_s),
            "branches": [
                {
                    "frequency_rad_s": b.frequency_rad_s[:, i].tolist(),
                    "damping_ratio": zeta[:, i].tolist(),
                    "growth_rate_1_s": growth[:, i].tolist(),
                }
                for i in range(b.n_branches)
            ],
            "min_damping_ratio": np.min(zeta, axis=1).tolist(),
            "first_unstable_speed_m_s": self.first_unstable_speed_m_s,
        }


def _si_gains(gains, convention: str, speed_m_s: float, panel_chord_m: float):
    from aeroservo.controllers import VelocityFeedback

    law = VelocityFeedback.from_convention(
        gains[0], gains[1], convention, speed_m_s=speed_m_s, panel_chord_m=panel_chord_m
    )
    return law.g1_rad_per_m_s, law.g2_s


def _check_gains(gains, convention: str) -> tuple[float, float]:
    from aeroservo.controllers.laws import GAIN_CONVENTIONS

    if convention not in GAIN_CONVENTIONS:
        raise ArgumentError(
            f"gain_convention = {convention!r}: choose from {list(GAIN_CONVENTIONS)}"
        )
    values = tuple(float(g) for g in gains)
    if len(values) != 2 or not all(math.isfinite(g) for g in values):
        raise ArgumentError(f"gains = {gains!r}: expected two finite numbers (G1, G2)")
    return values


def _model(case, speed_m_s: float, alpha_rad: float, curvature: str):
    from aeroservo.linear import linearize

    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise ArgumentError(f"speed_m_s = {speed_m_s!r}: must be a finite speed > 0 m/s")
    if not math.isfinite(alpha_rad):
        raise ArgumentError(f"alpha_rad = {alpha_rad!r}: must be a finite angle")
    return linearize(case, speed_m_s=speed_m_s, alpha_rad=alpha_rad, curvature=curvature)


def _law_on_wing(case, alpha_rad, gains, gain_convention, actuator_time_constant_s) -> dict:
    """The fields both loci record alike: the wing, its angle and in-vacuo frequencies, the
    law's gains as given and its actuator."""
    from aeroservo.structure import build_modal_model

    return {
        "case_name": case.name,
        "alpha_rad": alpha_rad,
        "gains": tuple(gains),
        "gain_convention": gain_convention,
        "actuator_time_constant_s": actuator_time_constant_s,
        "natural_frequencies_rad_s": np.asarray(
            build_modal_model(case).natural_frequencies_rad_s, dtype=float
        ),
    }


def _structural_targets(model, case, speed_m_s: float) -> np.ndarray:
    """Eigenvalues of the full model with the largest structural share (one per mode)."""
    values, vectors = np.linalg.eig(np.asarray(model.system.A))
    scale = circulation_scale_m2_s(case, speed_m_s)
    mask = structural_mode_mask(values, vectors, model.system.state_labels, model.n_q, scale)
    return values[mask]


def _nearest_selector(targets: np.ndarray) -> Callable[[np.ndarray], np.ndarray]:
    """``select`` mask: the eigenvalue nearest to each target (the reduced model keeps the
    structural eigenvalues of the full one to ~1e-6)."""

    def select(eigenvalues):
        chosen = np.zeros(np.size(eigenvalues), dtype=bool)
        for z in targets:
            chosen[int(np.argmin(np.abs(np.asarray(eigenvalues) - z)))] = True
        return chosen

    return select


def _full_model_check(plant, gain_row, scale: float, tracked_s: np.ndarray, dt_s: float) -> float:
    full = np.linalg.eigvals(closed_loop_matrix(plant, scale * np.array([gain_row])))
    with np.errstate(divide="ignore"):
        s_full = np.log(full.astype(complex)) / dt_s
    return max(
        float(np.min(np.abs(s_full - value)) / max(abs(value), 1e-12)) for value in tracked_s
    )


def wing_gain_locus(
    case,
    speed_m_s: float,
    gains: tuple[float, float],
    scales,
    *,
    alpha_rad: float = 0.0,
    gain_convention: str = "si",
    curvature: str = "linear",
    reduce: bool = True,
    actuator_time_constant_s: float = 0.0,
) -> WingGainLocus:
    """Root locus of ``beta = k (G1 vdot + G2 phidot)`` over the scale ``k`` at one speed.

    Parameters
    ----------
    case : WingCase
        The wing, linearised at ``speed_m_s`` [m/s] and ``alpha_rad``.
    speed_m_s : float
        Freestream speed of the locus [m/s].
    gains : (float, float)
        ``(G1, G2)`` in ``gain_convention``; SI: G1 [rad/(m/s)], G2 [s].
    scales : array_like, shape (n_scales,)
        Gain scales ``k`` >= 0 [-], strictly increasing.
    alpha_rad : float
        Root angle of attack [rad].
    gain_convention : str
        ``"si"``, ``"thesis"`` (non-dimensional rates, beta in rad) or ``"thesis-deg"``.
    curvature : str
        ``"linear"`` or ``"nonlinear"`` bending terms of the equilibrium.
    reduce : bool
        Compute the locus on a balanced truncation (:data:`REDUCTION_HANKEL_TOL`).
    actuator_time_constant_s : float
        First-order actuator lag [s]; 0 = ideal.

    Returns
    -------
    WingGainLocus
        The structural branches tracked along ``k``, the truncation's error bound and the
        check of the largest scale against the full closed loop.

    Examples
    --------
    >>> import numpy as np, aeroservo as asv
    >>> case = asv.load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> r = asv.wing_gain_locus(case, 100.0, (-5, 50), np.linspace(0, 1, 3),
    ...                         alpha_rad=0.02, gain_convention="thesis")  # doctest: +SKIP
    >>> r.locus.stable_intervals  # doctest: +SKIP
    """
    g = _check_gains(gains, gain_convention)
    scales = np.asarray(scales, dtype=float)
    model = _model(case, speed_m_s, alpha_rad, curvature)
    g1, g2 = _si_gains(g, gain_convention, speed_m_s, case_panel_chord_m(case))
    plant = velocity_feedback_plant(model.system, actuator_time_constant_s)
    bound, loop_plant = 0.0, plant
    if reduce:
        from aeroservo.lti.reduction import balanced_truncation

        reduced = balanced_truncation(plant, hankel_tol=REDUCTION_HANKEL_TOL)
        loop_plant, bound = reduced.system, reduced.error_bound
    select = _nearest_selector(_structural_targets(model, case, speed_m_s))
    locus = velocity_feedback_locus(loop_plant, g1, g2, scales, select=select)
    s = locus.branches.continuous_eigenvalues
    check = _full_model_check(plant, [g1, g2], float(scales[-1]), s[-1], model.dt_s)
    return WingGainLocus(
        speed_m_s=speed_m_s,
        g1_rad_per_m_s=g1,
        g2_s=g2,
        dt_s=model.dt_s,
        n_states_full=plant.nstates,
        n_states_locus=loop_plant.nstates,
        reduction_error_bound=bound,
        full_model_check_rel=check,
        locus=locus,
        **_law_on_wing(case, alpha_rad, gains, gain_convention, actuator_time_constant_s),
    )


def wing_speed_locus(
    case,
    speeds_m_s,
    gains: tuple[float, float],
    *,
    alpha_rad: float = 0.0,
    gain_convention: str = "si",
    curvature: str = "linear",
    actuator_time_constant_s: float = 0.0,
    progress: Callable[[int, int], None] | None = None,
) -> WingSpeedLocus:
    """Closed-loop eigenvalues of the velocity feedback against speed (``k = 1``).

    Parameters
    ----------
    case : WingCase
    speeds_m_s : array_like, shape (n_speeds,)
        Strictly increasing speeds > 0 [m/s].
    gains, alpha_rad, gain_convention, curvature, actuator_time_constant_s
        As :func:`wing_gain_locus`.
    progress : callable, optional
        ``progress(done, total)`` after each speed.

    Returns
    -------
    WingSpeedLocus
        The branches chosen at the first speed (structural share), tracked in the s-plane.

    Examples
    --------
    >>> import aeroservo as asv
    >>> case = asv.load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> r = asv.wing_speed_locus(case, [90.0, 100.0], (0.0, 0.0), alpha_rad=0.02)  # doctest: +SKIP
    >>> r.first_unstable_speed_m_s  # doctest: +SKIP
    """
    g = _check_gains(gains, gain_convention)
    speeds = np.asarray(speeds_m_s, dtype=float)
    panel_chord_m = case_panel_chord_m(case)
    items, dt_list, si = [], [], []
    for i, speed in enumerate(speeds):
        model = _model(case, float(speed), alpha_rad, curvature)
        g1, g2 = _si_gains(g, gain_convention, float(speed), panel_chord_m)
        si.append((g1, g2))
        plant = velocity_feedback_plant(model.system, actuator_time_constant_s)
        values, vectors = np.linalg.eig(closed_loop_matrix(plant, [[g1, g2]]))
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.log(values.astype(complex)) / model.dt_s
        # Eigenvalues in s differ in dt from speed to speed: track in the s-plane.
        items.append((s, vectors))
        if i == 0:
            first = structural_mode_mask(
                values,
                vectors,
                model.system.state_labels,
                model.n_q,
                circulation_scale_m2_s(case, float(speed)),
            )
        dt_list.append(model.dt_s)
        if progress:
            progress(i + 1, len(speeds))
    finite = [(np.where(np.isfinite(s), s, -1e9), v) for s, v in items]
    branches = track_eigenvalues(finite, speeds, select=lambda values: first)
    return WingSpeedLocus(
        speeds_m_s=speeds,
        si_gains=si,
        dt_s=dt_list,
        branches=branches,
        **_law_on_wing(case, alpha_rad, gains, gain_convention, actuator_time_constant_s),
    )
