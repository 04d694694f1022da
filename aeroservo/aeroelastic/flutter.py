r"""Flutter and divergence boundaries from speed sweeps of the linear models.

``method="uvlm"``: at every speed the static equilibrium is solved again (angle fixed, or
trimmed to a lift as thesis 5.3) and the frozen-wake model of
:mod:`aeroservo.linear.linearize` built; its aeroelastic eigenvalues ``z`` map to
``s = ln(z) / dt``. The branches are followed across speeds by the continuity of the
structural part of their eigenvectors (:func:`aeroservo.lti.tracking.track_eigenvalues`).
The flutter speed is the first downward zero crossing of a branch's damping ratio, refined
by bisection (re-linearising, the branch identified by eigenvector overlap) to
``speed_tol_m_s``; divergence is a real eigenvalue of the static aeroelastic stiffness
``K_ae = K - dQ/dq`` through zero (or no equilibrium at all), bisected the same way.

``method="pk"``: the strip-theory p-k solver (Theodorsen's function) on the same modal model
(:func:`aeroservo.aeroelastic.pk.wing_pk`), an independent quick estimate.

:func:`march_growth_check` is the built-in cross-check: the nonlinear march's dominant
growth rate at two speeds that bracket the flutter speed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from aeroservo.errors import CaseError, DivergenceError, SolverError

__all__ = [
    "FLUTTER_METHODS",
    "LABEL_MIN_FRACTION",
    "NYQUIST_FLAG_FRACTION",
    "FlutterResult",
    "branch_names",
    "flutter_sweep",
    "march_growth_check",
    "parse_speeds",
]

FLUTTER_METHODS = ("uvlm", "pk")
#: Branches at or above this fraction of the sampling Nyquist frequency pi / dt are flagged
#: and left out of the flutter search.
NYQUIST_FLAG_FRACTION = 0.9
#: A secondary structural coordinate appears in a branch's name from this energy fraction.
LABEL_MIN_FRACTION = 0.10


@dataclasses.dataclass(frozen=True, eq=False)
class FlutterResult:
    """A speed sweep's tracked branches and the boundaries found.

    Attributes
    ----------
    method : str
    speeds_m_s : ndarray, shape (n_speeds,)
    alpha_rad : ndarray, shape (n_speeds,)
        Angle of attack at each speed (constant, or the trim angle) [rad]; NaN for p-k.
    frequencies_rad_s : ndarray, shape (n_speeds, n_branches)
        Natural frequency |s| of each branch [rad/s] (NaN where no equilibrium exists).
    damping_ratio : ndarray, shape (n_speeds, n_branches)
        -Re s / |s| (positive: decaying) [-].
    branch_labels : tuple of str
    flutter_speed_m_s, flutter_frequency_rad_s : float or None
    flutter_branch : int or None
    divergence_speed_m_s : float or None
    seconds : float
        Wall time of the sweep (with the refinements) [s].
    row_status : tuple of str, length n_speeds
        ``"solved"``, or why a speed has no modes (no equilibrium: the solver's one-line
        reason; ``"after static divergence at ... m/s"``).
    nyquist_rad_s : ndarray, shape (n_speeds,)
        Sampling Nyquist frequency pi / dt of each speed's model (NaN where unsolved)
        [rad/s]; branches at or above 0.9 of it are flagged ``near_nyquist`` in the table
        and take no part in the flutter search (their damping is the sampling's, not the
        wing's).
    branch_energy : tuple of dict
        Per branch, the energy fractions of its dominant structural coordinates at the first
        solved speed (``{"C1": 0.77, "B1": 0.23}``); the branch labels are built from them.
    """

    method: str
    speeds_m_s: np.ndarray
    alpha_rad: np.ndarray
    frequencies_rad_s: np.ndarray
    damping_ratio: np.ndarray
    branch_labels: tuple
    flutter_speed_m_s: float | None
    flutter_frequency_rad_s: float | None
    flutter_branch: int | None
    divergence_speed_m_s: float | None
    seconds: float = 0.0
    n_linearisations: int = 0
    row_status: tuple = ()
    nyquist_rad_s: np.ndarray | None = None
    branch_energy: tuple = ()

    def table(self) -> list[dict]:
        """One row per speed: speed and, per branch, frequency and damping."""
        rows = []
        nyq = self.nyquist_rad_s
        for i, v in enumerate(self.speeds_m_s):
            row = {
                "speed_m_s": float(v),
                "alpha_rad": _none_if_nan(self.alpha_rad[i]),
                "modes": [
                    {
                        "branch": self.branch_labels[b],
                        "frequency_rad_s": _none_if_nan(self.frequencies_rad_s[i, b]),
                        "damping_ratio": _none_if_nan(self.damping_ratio[i, b]),
                    }
                    for b in range(len(self.branch_labels))
                ],
            }
            if self.row_status:
                row["status"] = self.row_status[i]
            if nyq is not None:
                row["nyquist_rad_s"] = _none_if_nan(nyq[i])
                for b, mode in enumerate(row["modes"]):
                    mode["near_nyquist"] = bool(
                        np.isfinite(nyq[i])
                        and self.frequencies_rad_s[i, b] >= NYQUIST_FLAG_FRACTION * nyq[i]
                    )
            rows.append(row)
        return rows

    def to_json(self) -> dict:
        return {
            "method": self.method,
            "flutter_speed_m_s": self.flutter_speed_m_s,
            "flutter_frequency_rad_s": self.flutter_frequency_rad_s,
            "flutter_branch": None
            if self.flutter_branch is None
            else self.branch_labels[self.flutter_branch],
            "divergence_speed_m_s": self.divergence_speed_m_s,
            "n_speeds": int(self.speeds_m_s.size),
            "n_speeds_requested": int(self.speeds_m_s.size),
            "n_speeds_solved": int(
                sum(st == "solved" for st in self.row_status)
                if self.row_status
                else np.sum(np.any(np.isfinite(self.frequencies_rad_s), axis=1))
            ),
            "branch_energy": list(self.branch_energy),
            "seconds": self.seconds,
            "n_linearisations": self.n_linearisations,
            "table": self.table(),
        }


def _none_if_nan(x):
    x = float(x)
    return None if not math.isfinite(x) else x


def parse_speeds(text: str) -> np.ndarray:
    """``"40:160:5"`` (start:stop:step, stop included) or ``"50,75,100"`` -> speeds [m/s].

    :func:`aeroservo.config.parse_range` for ``--speeds`` (values > 0; one speed is a sweep).
    """
    from aeroservo.config import parse_range

    return parse_range(text, "--speeds", minimum=0.0, inclusive=False, unit="m/s", min_count=1)


# ---------------------------------------------------------------------- UVLM sweep
@dataclasses.dataclass
class _Point:
    speed_m_s: float
    alpha_rad: float
    z: np.ndarray | None
    vectors: np.ndarray | None  # structural part, unit columns
    dt_s: float
    stiffness_min: float  # smallest real eigenvalue of K_ae / max diag K (<= 0: divergence)
    reason: str = "solved"


def _stiffness_indicator(system, q) -> float:
    from aeroservo.coupled.static import aeroelastic_stiffness

    K_ae = aeroelastic_stiffness(system, q)
    ev = np.linalg.eigvals(K_ae / np.diag(system.model.stiffness_matrix).max())
    real = ev[np.abs(ev.imag) <= 1e-9 * np.abs(ev).max()].real
    return float(real.min()) if real.size else float(ev.real.min())


def _trim(make, lift_N, guess_rad):
    """trim_alpha from a guess; its second probe is 0.5 deg above the first, which at high
    speed can leave the model's range, so a failed start is retried 0.5 deg lower."""
    from aeroservo.coupled.static import trim_alpha

    try:
        return trim_alpha(make, lift_N, alpha0_rad=guess_rad)
    except DivergenceError as exc:
        if getattr(exc, "cause", "") == "static divergence":
            raise
        return trim_alpha(make, lift_N, alpha0_rad=guess_rad - math.radians(0.5))


def _analyse(case, speed, alpha_rad, trim_lift_N, curvature, lin_kwargs, loop=None) -> _Point:
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.linear.linearize import linearize

    def make(alpha):
        return AeroelasticSystem(case, speed_m_s=speed, alpha_rad=alpha, curvature=curvature)

    try:
        if trim_lift_N is not None:
            alpha, static = _trim(make, trim_lift_N, alpha_rad)
        else:
            alpha = alpha_rad
            static = solve_static(make(alpha))
    except (DivergenceError, SolverError) as exc:
        # no equilibrium: static divergence, or a deflection beyond the model's range
        # (not a divergence: the indicator is left undefined)
        diverged = getattr(exc, "cause", "") == "static divergence"
        reason = "no equilibrium: " + (str(exc).splitlines() or [type(exc).__name__])[0]
        return _Point(
            speed, float("nan"), None, None, float("nan"), -1.0 if diverged else np.nan, reason
        )
    system = make(alpha)
    indicator = _stiffness_indicator(system, static.q)
    model = linearize(
        case,
        speed_m_s=speed,
        alpha_rad=alpha,
        curvature=curvature,
        static_solution=static,
        **lin_kwargs,
    )
    z, vecs = model.eigen()[:2] if loop is None else _closed_loop_modes(case, speed, model, *loop)
    ys = vecs[model.structural_slice()]
    ys = ys / np.maximum(np.linalg.norm(ys, axis=0), 1e-300)
    return _Point(speed, float(alpha), z, ys, model.dt_s, indicator)


def _closed_loop_modes(case, speed, model, controller, actuator):
    """Aeroelastic eigenvalues of the full-order closed loop (``close_loop``: exactly as the
    march applies the controller), the structural branches picked by eigenvector share."""
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.controllers import close_loop

    loop = close_loop(model.system, controller, speed_m_s=speed, actuator=actuator)
    values, vectors = np.linalg.eig(np.asarray(loop.A))
    scale = math.pi * speed * case.geometry.root_chord_m  # circulation of unit incidence
    mask = structural_mode_mask(values, vectors, loop.state_labels, model.n_q, scale)
    z, v = values[mask].astype(complex), vectors[:, mask]
    order = np.argsort(np.abs(np.log(z) / model.dt_s))
    return z[order], v[:, order]


def _damping(z, dt):
    """Damping ratio (:func:`aeroservo.lti.tracking.damping_ratio`) and ``|s|`` of discrete
    eigenvalues ``z`` of step ``dt`` [s]."""
    from aeroservo.lti.tracking import damping_ratio

    s = np.log(np.asarray(z, dtype=complex)) / dt
    return damping_ratio(s), np.abs(s)


def _match(point: _Point, reference_vector: np.ndarray) -> int:
    ov = np.abs(point.vectors.conj().T @ reference_vector)
    return int(np.argmax(ov))


def flutter_sweep(
    case,
    speeds_m_s,
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    method: str = "uvlm",
    curvature: str | None = None,
    speed_tol_m_s: float = 0.1,
    progress: Callable[[int, int], None] | None = None,
    controller=None,
    actuator=None,
    **linearize_kwargs,
) -> FlutterResult:
    """Flutter and divergence speeds from a sweep (see the module notes).

    Parameters
    ----------
    case : WingCase or str
    speeds_m_s : array_like, shape (n_speeds,)
        Strictly increasing speeds > 0 [m/s].
    alpha_rad : float, optional
        Fixed angle of attack [rad] (the trim's starting guess with ``trim_lift_N``).
    trim_lift_N : float, optional
        Re-trim the angle at each speed to carry this lift [N] (thesis 5.3).
    method : {"uvlm", "pk"}
    curvature : {"linear", "nonlinear"}, optional
    speed_tol_m_s : float
        Width of the final bisection bracket [m/s].
    progress : callable, optional
        ``progress(done, total)`` after each speed.
    controller : Controller, optional
        Close the loop at every speed (``aeroservo.controllers.close_loop`` on the full-order
        model, with ``actuator``) before the eigen-analysis: the closed-loop boundary.
    actuator : Actuator, optional
        The actuator of the closed loop (default ideal).
    **linearize_kwargs
        Passed to :func:`aeroservo.linear.linearize.linearize` (e.g. ``near_wake_rows``).

    Returns
    -------
    FlutterResult

    Examples
    --------
    >>> import numpy as np, aeroservo as asv
    >>> pk = asv.flutter_sweep("luton1991", np.arange(60.0, 91.0, 5.0), method="pk")
    >>> round(pk.flutter_speed_m_s, 1)  # strip theory: thesis 75.8 m/s
    75.8
    >>> case = asv.load_case("luton1991", ["discretisation.n_chord=2", "discretisation.n_span=8"])
    >>> uvlm = asv.flutter_sweep(case, [70.0, 80.0, 90.0], alpha_rad=0.03)  # doctest: +SKIP
    """
    import time

    from aeroservo.config import load_case

    if isinstance(case, str):
        case = load_case(case)
    if method not in FLUTTER_METHODS:
        raise CaseError(f"method = {method!r}: choose from {list(FLUTTER_METHODS)}")
    speeds = np.asarray(speeds_m_s, dtype=float).ravel()
    if speeds.size < 1 or not np.all(np.isfinite(speeds)) or np.any(speeds <= 0):
        raise CaseError("speeds_m_s: need one or more finite speeds > 0 [m/s]")
    if np.any(np.diff(speeds) <= 0):
        raise CaseError("speeds_m_s: speeds must increase strictly [m/s]")
    if not (speed_tol_m_s > 0):
        raise CaseError(f"speed_tol_m_s = {speed_tol_m_s!r}: must be > 0 [m/s]")
    t0 = time.perf_counter()
    if method == "pk" and controller is not None:
        raise CaseError("controller: the closed-loop boundary needs method = 'uvlm' (not 'pk')")
    if method == "pk":
        return _pk(case, speeds, speed_tol_m_s, t0)
    if trim_lift_N is None and alpha_rad is None:
        raise CaseError("give alpha_rad or trim_lift_N for the UVLM sweep")
    loop = None if controller is None else (controller, actuator)
    a0 = math.radians(2.0) if alpha_rad is None else float(alpha_rad)

    last: list = []  # (speed, alpha) of the last equilibrium: the trim's starting guess

    def analyse(v):
        guess = a0
        if trim_lift_N is not None and last:
            v_prev, a_prev = last[-1]
            guess = a_prev * (v_prev / v) ** 2  # lift ~ dynamic pressure x angle
        p = _analyse(case, float(v), guess, trim_lift_N, curvature, linearize_kwargs, loop)
        if p.z is not None and trim_lift_N is not None:
            last.append((float(v), p.alpha_rad))
        return p

    points: list[_Point] = []
    for i, v in enumerate(speeds):
        p = analyse(v)
        points.append(p)
        if progress is not None:
            progress(i + 1, speeds.size)
        if p.z is None and p.stiffness_min < 0:  # static divergence: none beyond either
            for w in speeds[i + 1 :]:
                points.append(
                    _Point(
                        float(w),
                        float("nan"),
                        None,
                        None,
                        float("nan"),
                        -1.0,
                        f"after static divergence at {float(v):g} m/s",
                    )
                )
            if progress is not None:
                progress(speeds.size, speeds.size)
            break
    n_lin = sum(p.z is not None for p in points)
    good = [i for i, p in enumerate(points) if p.z is not None]
    if not good:
        raise SolverError("no static equilibrium at any speed of the sweep (divergence)")
    from aeroservo.lti.tracking import track_eigenvalues

    branches = track_eigenvalues([(points[i].z, points[i].vectors) for i in good], speeds[good])
    n_b = branches.n_branches
    freq = np.full((speeds.size, n_b), np.nan)
    zeta = np.full((speeds.size, n_b), np.nan)
    vecs = np.full((speeds.size, points[good[0]].vectors.shape[0], n_b), np.nan, dtype=complex)
    for k, i in enumerate(good):
        d, m = _damping(branches.eigenvalues[k], points[i].dt_s)
        freq[i], zeta[i] = m, d
        vecs[i] = branches.eigenvectors[k]
    from aeroservo.structure import build_modal_model

    modal = build_modal_model(case)
    energy = _energy_fractions(modal, vecs[good[0]])
    labels = branch_names(energy, tuple(modal.labels))
    branch_energy = tuple(
        {modal.labels[j]: round(float(e[j]), 4) for j in np.argsort(e)[::-1] if e[j] >= 0.01}
        for e in energy
    )
    nyquist = np.array([math.pi / p.dt_s if p.z is not None else np.nan for p in points])
    near_nyq = freq >= NYQUIST_FLAG_FRACTION * nyquist[:, None]

    # ---- flutter: first downward damping crossing, bisected
    flutter = None
    for k in range(len(good) - 1):
        i, j = good[k], good[k + 1]
        cross = [
            b
            for b in range(n_b)
            if zeta[i, b] > 0 >= zeta[j, b] and not (near_nyq[i, b] or near_nyq[j, b])
        ]
        if cross:
            b = min(cross, key=lambda b: zeta[i, b] / (zeta[i, b] - zeta[j, b]))
            flutter = (i, j, b)
            break
    f_speed = f_freq = f_branch = None
    if flutter is not None:
        i, j, b = flutter
        lo, hi = speeds[i], speeds[j]
        z_lo, z_hi = zeta[i, b], zeta[j, b]
        w_lo, w_hi = freq[i, b], freq[j, b]
        ref = vecs[i, :, b]
        while hi - lo > speed_tol_m_s:
            mid = 0.5 * (lo + hi)
            p = analyse(mid)
            n_lin += 1
            if p.z is None:
                raise SolverError(
                    f"flutter bisection: no static equilibrium at {mid:.2f} m/s between two "
                    "speeds that have one"
                )
            k_m = _match(p, ref)
            d, m = _damping(p.z[k_m], p.dt_s)
            if d > 0:
                lo, z_lo, w_lo, ref = mid, d, m, p.vectors[:, k_m]
            else:
                hi, z_hi, w_hi = mid, d, m
        frac = z_lo / (z_lo - z_hi) if z_lo != z_hi else 0.5
        f_speed = float(lo + frac * (hi - lo))
        f_freq = float(w_lo + frac * (w_hi - w_lo))
        f_branch = b

    # ---- divergence: the static stiffness indicator through zero (or no equilibrium)
    ind = np.array([p.stiffness_min for p in points])
    d_speed = None
    for k in range(speeds.size - 1):
        if ind[k] > 0 and ind[k + 1] <= 0:  # NaN (no equilibrium, not divergence) skips
            lo, hi, i_lo, i_hi = speeds[k], speeds[k + 1], ind[k], ind[k + 1]
            while hi - lo > speed_tol_m_s:
                mid = 0.5 * (lo + hi)
                p = _static_only(case, mid, a0, trim_lift_N, curvature)
                if not np.isfinite(p):
                    break
                if p > 0:
                    lo, i_lo = mid, p
                else:
                    hi, i_hi = mid, p
            d_speed = float(lo + (i_lo / (i_lo - i_hi) if i_lo != i_hi else 0.5) * (hi - lo))
            break
    return FlutterResult(
        method="uvlm",
        speeds_m_s=speeds,
        alpha_rad=np.array([p.alpha_rad for p in points]),
        frequencies_rad_s=freq,
        damping_ratio=zeta,
        branch_labels=labels,
        flutter_speed_m_s=f_speed,
        flutter_frequency_rad_s=f_freq,
        flutter_branch=f_branch,
        divergence_speed_m_s=d_speed,
        seconds=time.perf_counter() - t0,
        n_linearisations=n_lin,
        row_status=tuple(p.reason for p in points),
        nyquist_rad_s=nyquist,
        branch_energy=branch_energy,
    )


def _energy_fractions(modal, vectors: np.ndarray) -> np.ndarray:
    """Energy fraction of each structural coordinate in each branch, shape (n_b, n_q).

    ``vectors`` (2 n_q, n_b) holds the branches' structural eigenvector parts ``[q, qdot]``;
    coordinate j carries ``K_jj |q_j|^2 + M_jj |qdot_j|^2`` (twice its peak strain plus
    kinetic energy for a lightly damped mode), normalised over the coordinates.
    """
    n_q = modal.n_q
    k = np.diag(np.asarray(modal.stiffness_matrix, dtype=float))
    m = np.diag(np.asarray(modal.mass_matrix, dtype=float))
    q, qd = vectors[:n_q], vectors[n_q : 2 * n_q]
    e = k[:, None] * np.abs(q) ** 2 + m[:, None] * np.abs(qd) ** 2
    e = np.where(np.isfinite(e), e, 0.0)
    total = np.maximum(e.sum(axis=0, keepdims=True), 1e-300)
    return (e / total).T


def branch_names(energy: np.ndarray, labels: tuple) -> tuple:
    """Names of branches from their energy fractions, e.g. ``"C1 (B1 23 %)"``.

    The dominant coordinate names the branch; every other one with at least
    :data:`LABEL_MIN_FRACTION` of the energy follows in brackets with its percentage. Equal
    names get ``#2``, ``#3`` in order. The name depends on the eigenvector only, so a rerun of
    the same wing gives the same names.

    Parameters
    ----------
    energy : ndarray, shape (n_branches, n_q)
    labels : tuple of str, length n_q

    Returns
    -------
    tuple of str
    """
    names = []
    for e in np.asarray(energy, dtype=float):
        order = np.argsort(e)[::-1]
        head = labels[order[0]]
        extra = [f"{labels[j]} {100 * e[j]:.0f} %" for j in order[1:] if e[j] >= LABEL_MIN_FRACTION]
        names.append(head + (f" ({', '.join(extra)})" if extra else ""))
    seen: dict = {}
    out = []
    for n in names:
        seen[n] = seen.get(n, 0) + 1
        out.append(n if seen[n] == 1 else f"{n} #{seen[n]}")
    return tuple(out)


def _static_only(case, speed, alpha_rad, trim_lift_N, curvature) -> float:
    from aeroservo.coupled.static import solve_static
    from aeroservo.coupled.system import AeroelasticSystem

    def make(alpha):
        return AeroelasticSystem(case, speed_m_s=speed, alpha_rad=alpha, curvature=curvature)

    try:
        if trim_lift_N is not None:
            alpha, static = _trim(make, trim_lift_N, alpha_rad)
        else:
            alpha, static = alpha_rad, solve_static(make(alpha_rad))
    except (DivergenceError, SolverError) as exc:
        return -1.0 if getattr(exc, "cause", "") == "static divergence" else float("nan")
    return _stiffness_indicator(make(alpha), static.q)


def _pk(case, speeds, speed_tol_m_s, t0) -> FlutterResult:
    import time

    from aeroservo.aeroelastic.pk import wing_pk
    from aeroservo.structure import build_modal_model

    model = build_modal_model(case)
    res = wing_pk(model, case, speeds, speed_tol_m_s=speed_tol_m_s)
    freq = np.abs(np.asarray(res.eigenvalues))
    return FlutterResult(
        method="pk",
        speeds_m_s=np.asarray(res.speeds_m_s, dtype=float),
        alpha_rad=np.full(len(res.speeds_m_s), np.nan),
        frequencies_rad_s=freq,
        damping_ratio=np.asarray(res.damping_ratio, dtype=float),
        branch_labels=tuple(res.root_labels),
        flutter_speed_m_s=res.flutter_speed_m_s,
        flutter_frequency_rad_s=res.flutter_frequency_rad_s,
        flutter_branch=None if res.flutter is None else int(res.flutter.root),
        divergence_speed_m_s=res.divergence_speed_m_s,
        seconds=time.perf_counter() - t0,
    )


# ---------------------------------------------------------------------- march check
def march_growth_check(
    case,
    speeds_m_s,
    *,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    duration_s: float = 2.0,
    tip_twist_rad: float = math.radians(0.5),
    fit_window: float = 0.8,
) -> list[dict]:
    """Dominant growth rate of the nonlinear march at each speed (released tip twist).

    The wing starts at the static equilibrium with the wake developed, receives
    ``tip_twist_rad`` through the first torsion mode, and the dominant mode of the tip twist
    over the last ``fit_window`` of ``duration_s`` is fitted (matrix pencil).

    Returns
    -------
    list of dict
        Per speed: ``speed_m_s``, ``alpha_rad``, ``growth_rate_1_s``, ``frequency_rad_s``,
        ``damping_ratio``, ``completed``.
    """
    from aeroservo.config import load_case
    from aeroservo.coupled.march import Disturbance, MarchSettings, simulate
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.results.modal_fit import dominant_mode

    if isinstance(case, str):
        case = load_case(case)
    if not (duration_s > 0):
        raise CaseError(f"duration_s = {duration_s!r}: must be > 0 [s]")
    out = []
    for v in np.atleast_1d(np.asarray(speeds_m_s, dtype=float)):
        v = float(v)
        if trim_lift_N is not None:
            a0 = math.radians(2.0) if alpha_rad is None else alpha_rad

            def make(a, v=v):
                return AeroelasticSystem(case, speed_m_s=v, alpha_rad=a)

            alpha, _ = _trim(make, trim_lift_N, a0)
        else:
            if alpha_rad is None:
                raise CaseError("give alpha_rad or trim_lift_N")
            alpha = float(alpha_rad)
        system = AeroelasticSystem(case, speed_m_s=v, alpha_rad=alpha)
        n_steps = int(math.ceil(duration_s / system.dt_s))
        res = simulate(
            system,
            MarchSettings(n_steps=n_steps, disturbance=Disturbance(tip_twist_rad=tip_twist_rad)),
        )
        ds = res.dataset
        t = np.asarray(ds["time"])
        x = np.asarray(ds["tip_twist_rad"])
        fit = dominant_mode(t, x - x.mean(), fit_window=fit_window)
        out.append(
            {
                "speed_m_s": v,
                "alpha_rad": alpha,
                "growth_rate_1_s": float(fit.growth_rate_1_s),
                "frequency_rad_s": float(fit.frequency_rad_s),
                "damping_ratio": float(fit.damping_ratio),
                "completed": bool(res.completed),
            }
        )
    return out
