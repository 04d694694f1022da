r"""Root loci of static output feedback along a fixed gain direction (MIMO).

The plant ``x' = A x + B u`` (or ``x_{k+1} = ...``), ``y = C x + D u`` is closed with the
static output feedback ``u = K y``, ``K = kappa K_0``: a fixed gain matrix ``K_0``
(``n_inputs x n_outputs``) scaled by ``kappa >= 0``. Eliminating ``u``,

.. math::

    u = (I - K D)^{-1} K C x, \qquad A_{cl}(\kappa) = A + B (I - \kappa K_0 D)^{-1}
    \kappa K_0 C .

python-control's ``root_locus_map`` is SISO only and uses the negative-feedback convention
``1 + k G = 0`` (``u = -k y``); the same locus is ``K_0 = -1`` here (see
:func:`siso_root_locus`). Loci are followed by eigenvector continuity
(:mod:`aeroservo.lti.tracking`), and the scales where the loop changes stability are
found on the grid and refined by bisection of the largest growth rate.

As ``kappa -> infinity`` branches end at the transmission zeros of the loop
``(A, B, K_0 C, K_0 D)`` (square, ``n_inputs x n_inputs``) or go to infinity.

Generic: nothing of the wing. The wing's velocity-feedback loci are in
:mod:`aeroservo.aeroelastic.velocity_locus`, the plot in :mod:`aeroservo.figures.rootlocus`.
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np
import scipy.optimize

from aeroservo.errors import CaseError, SolverError
from aeroservo.lti.tracking import EigenBranches, track_eigenvalues

__all__ = [
    "RootLocus",
    "StabilityChange",
    "closed_loop_matrix",
    "gain_root_locus",
    "siso_root_locus",
]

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

    def closed_loop_eigenvalues(self, scale: float) -> np.ndarray:
        """Eigenvalues of the loop closed with ``K = scale K_0`` (complex, unordered)."""
        return np.linalg.eigvals(closed_loop_matrix(self.plant, scale * self.gain_direction))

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
        :func:`aeroservo.lti.tracking.track_eigenvalues`).
    min_overlap : float
        Eigenvector overlap below which a branch is continued by eigenvalue distance.
    select : callable, optional
        ``select(eigenvalues (n,)) -> bool mask`` choosing the branches to track at the first
        scale (see :func:`aeroservo.lti.tracking.track_eigenvalues`); the stability test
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
