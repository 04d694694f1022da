r"""Root loci of static output feedback along a fixed gain direction (MIMO), and plots.

The plant ``x' = A x + B u`` (or ``x_{k+1} = ...``), ``y = C x + D u`` is closed with the
static output feedback ``u = K y``, ``K = kappa K_0``: a fixed gain matrix ``K_0``
(``n_inputs x n_outputs``) scaled by ``kappa >= 0``. Eliminating ``u``,

.. math::

    u = (I - K D)^{-1} K C x, \qquad A_{cl}(\kappa) = A + B (I - \kappa K_0 D)^{-1}
    \kappa K_0 C .

python-control's ``root_locus_map`` is SISO only and uses the negative-feedback convention
``1 + k G = 0`` (``u = -k y``); the same locus is ``K_0 = -1`` here (see
:func:`siso_root_locus`). Loci are followed by eigenvector continuity
(:mod:`aeroservo.linear.tracking`), and the scales where the loop changes stability are
found on the grid and refined by bisection of the largest growth rate.

As ``kappa -> infinity`` branches end at the transmission zeros of the loop
``(A, B, K_0 C, K_0 D)`` (square, ``n_inputs x n_inputs``) or go to infinity.
"""

from __future__ import annotations

import dataclasses
import math
import os
import tempfile
from pathlib import Path

import control as ct
import numpy as np
import scipy.optimize

from aeroservo import signals
from aeroservo.errors import CaseError, SolverError
from aeroservo.linear.tracking import EigenBranches, track_eigenvalues

__all__ = [
    "RootLocus",
    "StabilityChange",
    "VELOCITY_SENSOR_OUTPUTS",
    "aeroelastic_selector",
    "closed_loop_matrix",
    "gain_root_locus",
    "plot_root_locus",
    "siso_root_locus",
    "structural_mode_mask",
    "velocity_feedback_locus",
    "velocity_feedback_plant",
]

#: Outputs the thesis's law (eq. 5.1) feeds back: bending velocity and twist rate at 0.95 L
#: (:mod:`aeroservo.signals`).
VELOCITY_SENSOR_OUTPUTS = signals.VELOCITY_SENSORS

#: Bisection tolerance on the gain scale, relative to the grid step that bracketed it.
_REFINE_RTOL = 1e-9


def _plant(sys) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    if not isinstance(sys, ct.StateSpace):
        raise CaseError(
            f"sys is a {type(sys).__name__}; a control.StateSpace is required (control.ss)"
        )
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    return A, B, C, D, bool(ct.isdtime(sys, strict=True))


def _gain(K0, n_inputs: int, n_outputs: int) -> np.ndarray:
    K0 = np.atleast_2d(np.asarray(K0, dtype=float))
    if K0.shape != (n_inputs, n_outputs):
        raise CaseError(
            f"gain_direction has shape {K0.shape}; (n_inputs, n_outputs) = "
            f"({n_inputs}, {n_outputs}) is required"
        )
    if not np.all(np.isfinite(K0)):
        raise CaseError("gain_direction contains non-finite entries; all must be finite")
    return K0


def closed_loop_matrix(sys: ct.StateSpace, gain) -> np.ndarray:
    """State matrix of the loop closed by static output feedback ``u = K y``.

    Parameters
    ----------
    sys : control.StateSpace
        Plant, discrete or continuous.
    gain : array_like, shape (n_inputs, n_outputs)
        Feedback gain ``K`` (positive-feedback convention: ``u = +K y``), in the plant's
        units (input per output).

    Returns
    -------
    ndarray, shape (n_states, n_states)
        ``A + B (I - K D)^{-1} K C``.
    """
    A, B, C, D, _ = _plant(sys)
    K = _gain(gain, B.shape[1], C.shape[0])
    loop = np.eye(B.shape[1]) - K @ D
    if np.linalg.cond(loop) > 1e12:
        raise CaseError("gain makes I - K D singular: the feedback loop is algebraically ill-posed")
    return A + B @ np.linalg.solve(loop, K @ C)


def _growth(A_cl: np.ndarray, discrete: bool) -> float:
    eigenvalues = np.linalg.eigvals(A_cl)
    # Discrete: log of the spectral radius, per sample; continuous: spectral abscissa.
    if discrete:
        radius = float(np.max(np.abs(eigenvalues)))
        return math.log(radius) if radius > 0 else -math.inf
    return float(np.max(eigenvalues.real))


@dataclasses.dataclass(frozen=True)
class StabilityChange:
    """A gain scale at which the closed loop changes stability.

    Attributes
    ----------
    scale : float
        Gain scale ``kappa`` of the change [-].
    becomes : str
        ``"unstable"`` (the loop destabilises as the scale grows) or ``"stable"``.
    """

    scale: float
    becomes: str


@dataclasses.dataclass(frozen=True)
class RootLocus:
    """Closed-loop eigenvalues along ``K = kappa K_0``.

    Attributes
    ----------
    scales : ndarray, shape (n_scales,)
        Gain scales ``kappa`` [-].
    branches : EigenBranches
        Tracked closed-loop eigenvalues (``parameter`` = ``scales``).
    gain_direction : ndarray, shape (n_inputs, n_outputs)
        ``K_0``.
    open_loop_poles : ndarray, complex
        Eigenvalues of ``A``.
    zeros : ndarray, complex
        Transmission zeros of ``(A, B, K_0 C, K_0 D)``, where finite branches end.
    stable : ndarray, shape (n_scales,), bool
        Whether the loop is stable at each scale.
    changes : tuple of StabilityChange
        The stability changes along the grid, refined by bisection, in increasing scale.
    discrete : bool
        Whether the plant is discrete (unit circle as the stability boundary).
    plant : control.StateSpace
        The open-loop plant.
    """

    scales: np.ndarray
    branches: EigenBranches
    gain_direction: np.ndarray
    open_loop_poles: np.ndarray
    zeros: np.ndarray
    stable: np.ndarray
    changes: tuple[StabilityChange, ...]
    discrete: bool
    plant: ct.StateSpace

    @property
    def eigenvalues(self) -> np.ndarray:
        """Closed-loop eigenvalues, (n_scales, n_states), complex."""
        return self.branches.eigenvalues

    @property
    def first_destabilising_scale(self) -> float | None:
        """Smallest scale at which the loop becomes unstable (``None`` if never)."""
        return next((c.scale for c in self.changes if c.becomes == "unstable"), None)

    @property
    def first_stabilising_scale(self) -> float | None:
        """Smallest scale at which the loop becomes stable (``None`` if never)."""
        return next((c.scale for c in self.changes if c.becomes == "stable"), None)

    @property
    def stable_intervals(self) -> list[tuple[float, float]]:
        """Ranges of the scale (within the grid) over which the loop is stable."""
        intervals = []
        start = float(self.scales[0]) if self.stable[0] else None
        for change in self.changes:
            if change.becomes == "stable":
                start = change.scale
            elif start is not None:
                intervals.append((start, change.scale))
                start = None
        if start is not None:
            intervals.append((start, float(self.scales[-1])))
        return intervals


def gain_root_locus(
    sys: ct.StateSpace,
    gain_direction,
    scales,
    *,
    n_branches: int | None = None,
    min_overlap: float = 0.5,
    select=None,
) -> RootLocus:
    """Closed-loop eigenvalues of ``u = kappa K_0 y`` over a grid of gain scales.

    Parameters
    ----------
    sys : control.StateSpace
        Plant, discrete or continuous (MIMO allowed).
    gain_direction : array_like, shape (n_inputs, n_outputs)
        ``K_0``, positive-feedback convention ``u = +kappa K_0 y`` (plant units).
    scales : array_like, shape (n_scales,)
        Gain scales, strictly increasing, at least 2.
    n_branches : int, optional
        Track only the least stable branches at the first scale (see
        :func:`aeroservo.linear.tracking.track_eigenvalues`).
    min_overlap : float
        Eigenvector overlap below which a branch is continued by eigenvalue distance.
    select : callable, optional
        ``select(eigenvalues (n,)) -> bool mask`` choosing the branches to track at the first
        scale (see :func:`aeroservo.linear.tracking.track_eigenvalues`); the stability test
        always uses every eigenvalue.

    Returns
    -------
    RootLocus
        The loci, the stability at each scale and the refined stability changes.
    """
    A, B, C, D, discrete = _plant(sys)
    K0 = _gain(gain_direction, B.shape[1], C.shape[0])
    kappa = np.asarray(scales, dtype=float).ravel()
    if kappa.size < 2 or not np.all(np.isfinite(kappa)) or np.any(np.diff(kappa) <= 0):
        raise CaseError("scales must be at least 2 finite, strictly increasing values")

    def a_closed(scale: float) -> np.ndarray:
        return closed_loop_matrix(sys, scale * K0)

    matrices = [a_closed(k) for k in kappa]
    dt = None
    if discrete:
        dt = 1.0 if sys.dt is True else float(sys.dt)
    branches = track_eigenvalues(
        matrices, kappa, dt_s=dt, n_branches=n_branches, min_overlap=min_overlap, select=select
    )
    growth = np.array([_growth(M, discrete) for M in matrices])
    stable = growth < 0
    changes = []
    for i in np.flatnonzero(stable[1:] != stable[:-1]):
        lo, hi = kappa[i], kappa[i + 1]
        try:
            root = scipy.optimize.brentq(
                lambda k: _growth(a_closed(k), discrete),
                lo,
                hi,
                xtol=_REFINE_RTOL * (hi - lo),
            )
        except ValueError as exc:  # growth exactly zero at an end point
            if growth[i] == 0 or growth[i + 1] == 0:
                root = lo if growth[i] == 0 else hi
            else:
                raise SolverError(
                    f"refining the stability change in [{lo}, {hi}] failed: {exc}"
                ) from None
        changes.append(StabilityChange(float(root), "unstable" if stable[i] else "stable"))
    loop = ct.ss(A, B, K0 @ C, K0 @ D, sys.dt)
    try:
        zeros = np.asarray(loop.zeros(), dtype=complex)
    except Exception:  # noqa: BLE001 - zeros are decoration; a failure must not stop the locus
        zeros = np.empty(0, dtype=complex)
    return RootLocus(
        scales=kappa,
        branches=branches,
        gain_direction=K0,
        open_loop_poles=np.linalg.eigvals(A),
        zeros=zeros,
        stable=stable,
        changes=tuple(changes),
        discrete=discrete,
        plant=sys,
    )


def velocity_feedback_plant(
    sys: ct.StateSpace, actuator_time_constant_s: float = 0.0
) -> ct.StateSpace:
    """The aileron-to-sensor-rates channel of a wing model, for the law of thesis eq. 5.1.

    Parameters
    ----------
    sys : control.StateSpace
        A model with an aileron input (``aileron_deflection_rad``, or ``aileron_command_rad``
        when it already holds the actuator [rad]) and the outputs
        :data:`VELOCITY_SENSOR_OUTPUTS` ([m/s], [rad/s]; optionally prefixed ``sensor_``).
    actuator_time_constant_s : float
        First-order actuator lag between the command and the aileron [s]; 0: ideal (the
        command is the deflection). A discrete model gets the exact zero-order-hold lag
        ``beta_{k+1} = a beta_k + (1 - a) u_k``, ``a = exp(-dt/tau)``, as one more state
        ``actuator_deflection_rad`` (a command computed at step k acts from step k on, so as
        tau -> 0 it becomes a one-sample delay, as in a sampled controller; the march
        integrates the lag implicitly and has no such delay); a continuous model gets
        ``beta' = (u - beta)/tau``.

    Returns
    -------
    control.StateSpace
        One input (``aileron_command_rad`` [rad]), two outputs (bending velocity [m/s], twist rate
        [rad/s]).
    """
    tau = float(actuator_time_constant_s)
    if not (math.isfinite(tau) and tau >= 0.0):
        raise CaseError(f"actuator_time_constant_s = {actuator_time_constant_s!r}: must be >= 0")
    if not isinstance(sys, ct.StateSpace):
        raise CaseError(f"sys is a {type(sys).__name__}; a control.StateSpace is required")
    inputs, outputs = list(sys.input_labels), list(sys.output_labels)
    # the deflection of a wing model, or the command of a plant that already holds an actuator
    choices = (signals.AILERON_DEFLECTION, signals.AILERON_COMMAND)
    aileron = next((name for name in choices if name in inputs), None)
    if aileron is None:
        raise CaseError(f"model inputs {inputs} hold no aileron input; need one of {list(choices)}")
    missing = [name for name in VELOCITY_SENSOR_OUTPUTS if name not in outputs]
    if missing:
        raise CaseError(
            f"model outputs {outputs} lack {missing} (the law feeds back "
            f"{list(VELOCITY_SENSOR_OUTPUTS)} at 0.95 L)"
        )
    i = inputs.index(aileron)
    rows = [outputs.index(o) for o in VELOCITY_SENSOR_OUTPUTS]
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    A, B, C, D = A, B[:, [i]], C[rows], D[np.ix_(rows, [i])]
    states = list(sys.state_labels)
    if tau > 0.0:
        n = A.shape[0]
        discrete = bool(sys.dt) and sys.dt is not True
        if discrete:
            a = math.exp(-float(sys.dt) / tau)
            lag_a, lag_b = a, 1.0 - a
        else:
            lag_a, lag_b = -1.0 / tau, 1.0 / tau
        A = np.block([[A, B], [np.zeros((1, n)), np.array([[lag_a]])]])
        B = np.vstack([np.zeros((n, 1)), [[lag_b]]])
        C = np.hstack([C, D])
        D = np.zeros((len(rows), 1))
        states.append(signals.ACTUATOR_DEFLECTION)
    return ct.ss(
        A,
        B,
        C,
        D,
        sys.dt,
        inputs=[signals.AILERON_COMMAND],
        outputs=list(VELOCITY_SENSOR_OUTPUTS),
        states=states,
        name=f"{sys.name}_rates",
    )


def aeroelastic_selector(max_frequency_rad_s: float, dt_s: float | None, max_damping: float = 0.6):
    """A ``select`` mask for :func:`gain_root_locus`: the structural (aeroelastic) region.

    Keeps complex roots in the upper half-plane with ``|s| <= max_frequency_rad_s`` and
    damping ratio ``<= max_damping``, and real roots with ``|s| <= max_frequency_rad_s / 10``
    (an overdamped bending root); wake and reduced-model roots lie outside.

    Parameters
    ----------
    max_frequency_rad_s : float
        Upper frequency of the region [rad/s] (e.g. 1.2 x the highest in-vacuo frequency).
    dt_s : float or None
        Sample time of discrete eigenvalues [s]; None for continuous ones.
    max_damping : float
        Largest damping ratio of a kept complex root [-].
    """

    def select(eigenvalues: np.ndarray) -> np.ndarray:
        z = np.asarray(eigenvalues, dtype=complex)
        if dt_s is None:
            s = z
        else:
            with np.errstate(divide="ignore"):
                s = np.log(z) / dt_s
        mag = np.abs(s)
        with np.errstate(invalid="ignore", divide="ignore"):
            zeta = -s.real / mag
        tol = 1e-9 * np.maximum(mag, 1.0)
        complex_root = (s.imag > tol) & (mag <= max_frequency_rad_s) & (zeta <= max_damping)
        real_root = (np.abs(z.imag) <= 1e-12) & (mag <= max_frequency_rad_s / 10.0)
        if dt_s is not None:
            real_root &= z.real > 0
        return complex_root | real_root

    return select


def structural_mode_mask(
    eigenvalues, eigenvectors, state_labels, n_modes: int, circulation_scale: float
) -> np.ndarray:
    """The ``n_modes`` eigenvalues of a wing model with the largest structural share.

    Parameters
    ----------
    eigenvalues : array_like, shape (n,), complex
    eigenvectors : array_like, shape (n_states, n), complex
    state_labels : sequence of str, length n_states
        ``q_*`` states are the generalised coordinates [m, rad]; ``wake_*`` and ``bound_*``
        are circulations [m^2/s] (the names of :mod:`aeroservo.linear.linearize`).
    n_modes : int
        Number of modes (a conjugate pair counts once), usually the number of coordinates.
    circulation_scale : float
        Circulation per unit incidence, ``pi V c`` [m^2/s]: circulations divided by it are
        comparable with the coordinates.

    Returns
    -------
    ndarray, shape (n,), bool
        True for the chosen eigenvalues, upper half-plane (or real) members only.

    Notes
    -----
    Share = ``|v_q|^2 / (|v_q|^2 + |v_circ / (pi V c)|^2)``. On the thesis wing the n_q
    structural (aeroelastic) modes have shares 6e-3..0.9, the next (aerodynamic lag) modes
    below 1.5e-3.
    """
    values = np.asarray(eigenvalues, dtype=complex)
    vectors = np.asarray(eigenvectors, dtype=complex)
    labels = list(state_labels)
    if vectors.shape != (len(labels), values.size):
        raise CaseError(
            f"eigenvectors have shape {vectors.shape}; ({len(labels)}, {values.size}) is required"
        )
    q = np.array([lab.startswith("q_") for lab in labels])
    circ = np.array([lab.startswith(("wake_", "bound_")) for lab in labels])
    if not q.any():
        raise CaseError("state_labels hold no q_* state; a wing model from linearize is required")
    sq = np.sum(np.abs(vectors[q]) ** 2, axis=0)
    sc = np.sum(np.abs(vectors[circ] / circulation_scale) ** 2, axis=0)
    share = sq / np.maximum(sq + sc, 1e-300)
    upper = values.imag >= -1e-12 * np.maximum(np.abs(values), 1.0)
    candidates = np.flatnonzero(upper)
    chosen = candidates[np.argsort(-share[candidates], kind="stable")[:n_modes]]
    mask = np.zeros(values.size, dtype=bool)
    mask[chosen] = True
    return mask


def velocity_feedback_locus(
    sys: ct.StateSpace,
    g1_rad_per_m_s: float,
    g2_s: float,
    scales,
    *,
    select=None,
    min_overlap: float = 0.5,
) -> RootLocus:
    """Root locus of ``beta = k (G1 vdot + G2 phidot)`` (thesis eq. 5.1) over the scale ``k``.

    Parameters
    ----------
    sys : control.StateSpace
        Wing model (see :func:`velocity_feedback_plant` for the signals it needs).
    g1_rad_per_m_s : float
        Gain on the bending velocity at 0.95 L [rad/(m/s)] (SI convention).
    g2_s : float
        Gain on the twist rate at 0.95 L [s].
    scales : array_like, shape (n_scales,)
        Values of ``k`` [-], strictly increasing.
    select, min_overlap
        As :func:`gain_root_locus`.

    Returns
    -------
    RootLocus
        With ``gain_direction = [[G1, G2]]`` on the two-output plant.
    """
    for name, value in (("g1_rad_per_m_s", g1_rad_per_m_s), ("g2_s", g2_s)):
        if not math.isfinite(value):
            raise CaseError(f"{name} = {value!r}: must be a finite number")
    plant = velocity_feedback_plant(sys)
    return gain_root_locus(
        plant, [[g1_rad_per_m_s, g2_s]], scales, select=select, min_overlap=min_overlap
    )


def siso_root_locus(sys, gains) -> tuple[np.ndarray, np.ndarray]:
    """SISO root locus through python-control (``1 + k G = 0``, i.e. ``u = -k y``).

    Parameters
    ----------
    sys : control.StateSpace or control.TransferFunction
        SISO plant.
    gains : array_like, shape (n_gains,)
        Gains ``k`` of the negative-feedback loop.

    Returns
    -------
    gains : ndarray, shape (n_gains,)
        The gains used.
    loci : ndarray, shape (n_gains, n_poles), complex
        Closed-loop poles per gain, in python-control's ordering.
    """
    if not isinstance(sys, ct.LTI) or sys.ninputs != 1 or sys.noutputs != 1:
        raise CaseError("sys must be a SISO control system (1 input, 1 output)")
    data = ct.root_locus_map(sys, gains=np.asarray(gains, dtype=float))
    return np.asarray(data.gains, dtype=float), np.asarray(data.loci, dtype=complex)


def plot_root_locus(
    locus: RootLocus,
    path: str | os.PathLike,
    *,
    title: str | None = None,
    continuous_plane: bool = False,
    dpi: int = 120,
    limits: tuple[float, float, float, float] | None = None,
) -> Path:
    """Draw a root locus to a PNG file (matplotlib, Agg, no global pyplot state).

    Parameters
    ----------
    locus : RootLocus
        From :func:`gain_root_locus`.
    path : str or os.PathLike
        Output file; written atomically (temporary file in the same folder, then replaced).
    title : str, optional
        Figure title.
    continuous_plane : bool
        For a discrete locus, draw ``s = ln(z) / dt`` in the s-plane instead of the z-plane.
    dpi : int
        Resolution [dots per inch].
    limits : (x_min, x_max, y_min, y_max), optional
        Axis limits (e.g. the structural region of the s-plane); default: all points.

    Returns
    -------
    pathlib.Path
        The written file.

    Notes
    -----
    Open-loop poles are crosses, transmission zeros circles, stability changes diamonds;
    discrete loci get the unit circle, continuous ones the imaginary axis.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if not isinstance(locus, RootLocus):
        raise CaseError(f"locus is a {type(locus).__name__}; a RootLocus is required")
    target = Path(path)
    if not target.parent.is_dir():
        raise CaseError(f"path = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    z_plane = locus.discrete and not continuous_plane
    branches = locus.branches
    values = (
        branches.eigenvalues if z_plane or not locus.discrete else branches.continuous_eigenvalues
    )

    def to_plane(points: np.ndarray) -> np.ndarray:
        if z_plane or not locus.discrete:
            return points
        with np.errstate(divide="ignore"):
            return np.log(points.astype(complex)) / branches.dt_s

    fig = Figure(figsize=(6.0, 5.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for b in range(values.shape[1]):
        ax.plot(values[:, b].real, values[:, b].imag, lw=1.2)
    poles = to_plane(locus.open_loop_poles)
    ax.plot(poles.real, poles.imag, "kx", ms=8, label="open-loop poles")
    if locus.zeros.size:
        zeros = to_plane(locus.zeros[np.isfinite(locus.zeros)])
        ax.plot(zeros.real, zeros.imag, "ko", mfc="none", ms=7, label="zeros")
    for i, change in enumerate(locus.changes):
        at_change = np.linalg.eigvals(
            closed_loop_matrix(locus.plant, change.scale * locus.gain_direction)
        )
        key = np.abs(at_change) if locus.discrete else at_change.real
        crossing_roots = to_plane(at_change[key >= np.max(key) - 1e-9 * max(1.0, abs(np.max(key)))])
        ax.plot(
            crossing_roots.real,
            crossing_roots.imag,
            "D",
            color="tab:red",
            ms=5,
            label="stability change" if i == 0 else None,
        )
    if z_plane:
        theta = np.linspace(0.0, 2.0 * np.pi, 361)
        ax.plot(np.cos(theta), np.sin(theta), "k--", lw=0.8)
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
    else:
        ax.axvline(0.0, color="k", ls="--", lw=0.8)
        ax.set_xlabel("Re s [1/s]")
        ax.set_ylabel("Im s [rad/s]")
    if limits is None:
        ax.set_aspect("equal", adjustable="datalim")
    else:
        ax.set_xlim(limits[0], limits[1])
        ax.set_ylim(limits[2], limits[3])
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    if title:
        ax.set_title(title)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            fig.savefig(handle, format="png", dpi=dpi)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    return target
