r"""Eigenvalue branches across a parameter sweep, damping crossings and stability bisection.

A flutter or root-locus study computes the eigenvalues of a state matrix at a sequence of
parameter values (airspeed, feedback-gain scale). Sorting each set by frequency or by
nearest eigenvalue mixes branches up wherever two branches pass close to each other; here a
branch is followed by the continuity of its **eigenvector**. Between consecutive parameter
values the overlap (the square root of the modal assurance criterion)

.. math::

    o_{ij} = \frac{|v_i^H w_j|}{\lVert v_i \rVert \, \lVert w_j \rVert} \in [0, 1]

of every previous eigenvector ``v_i`` with every new one ``w_j`` is computed, and the
branches are assigned by the Hungarian method (:func:`scipy.optimize.linear_sum_assignment`)
on the cost ``1 - o_ij``. The members of a complex-conjugate pair have conjugate eigenvectors,
which the overlap alone cannot always tell apart, so an assignment from the upper to the
lower half-plane costs an extra 2 (more than any overlap difference). Where the assigned
overlap of a branch is below ``min_overlap`` (eigenvectors rotating quickly, e.g. near a
coalescence), those branches are re-assigned by distance to the eigenvalue predicted by linear
extrapolation of the branch's last two values.

Discrete eigenvalues ``z`` of a model sampled at ``dt`` map to continuous ones by
``s = ln(z) / dt`` (principal branch; exact for a zero-order-hold sampling of a continuous
system whose frequencies are below the Nyquist frequency ``pi / dt``). The natural frequency
is ``|s|`` and the damping ratio ``zeta = -Re(s) / |s|`` (positive: decaying).

References
----------
.. [1] R. J. Allemang, D. L. Brown, "A correlation coefficient for modal vector analysis",
   Proc. 1st IMAC, 1982 (modal assurance criterion).
.. [2] H. W. Kuhn, "The Hungarian method for the assignment problem", Naval Research
   Logistics Quarterly 2, 83-97, 1955.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence

import numpy as np
import scipy.optimize

from aeroservo.errors import CaseError, SolverError

__all__ = [
    "BisectionResult",
    "EigenBranches",
    "bisect_speed",
    "crossing",
    "damping_ratio",
    "discrete_to_continuous",
    "drive_search",
    "growth_rate_indicator",
    "natural_frequency_rad_s",
    "sign_change_search",
    "track_eigenvalues",
]

#: Extra cost of assigning an eigenvalue in the upper half-plane to one in the lower one:
#: larger than the whole range (0..1) of ``1 - overlap``, so conjugates never swap while a
#: same-half-plane candidate exists.
_HALF_PLANE_PENALTY = 2.0


def discrete_to_continuous(eigenvalues_z, dt_s: float) -> np.ndarray:
    """Map discrete eigenvalues to continuous ones, ``s = ln(z) / dt``.

    Parameters
    ----------
    eigenvalues_z : array_like, complex
        Eigenvalues of a discrete state matrix (any shape) [-].
    dt_s : float
        Sample time [s].

    Returns
    -------
    ndarray, complex, same shape
        Continuous eigenvalues, principal branch (``|Im s| <= pi / dt``) [1/s]. A zero
        eigenvalue (dead-beat) maps to ``-inf``.
    """
    if not (isinstance(dt_s, int | float) and math.isfinite(dt_s) and dt_s > 0):
        raise CaseError(f"dt_s = {dt_s!r} is not allowed; give a finite sample time > 0 s")
    z = np.asarray(eigenvalues_z, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(z) / dt_s
    return np.where(z == 0, complex(-np.inf, 0.0), s)


def natural_frequency_rad_s(eigenvalues_s) -> np.ndarray:
    """Natural (undamped) frequency ``|s|`` [rad/s] of continuous eigenvalues.

    ``eigenvalues_s`` (array_like, complex, any shape) [1/s] gives a float array of its
    shape; see :func:`damping_ratio` for the companion ``zeta``.
    """
    return np.abs(np.asarray(eigenvalues_s, dtype=complex))


def damping_ratio(eigenvalues_s) -> np.ndarray:
    """Damping ratio ``zeta = -Re(s) / |s|`` of continuous eigenvalues: the package's one.

    For ``s = -zeta omega +- i omega sqrt(1 - zeta^2)`` it gives back ``zeta``. Two points
    need a convention, and every damping ratio in the package (certificates, marches' fits,
    flutter sweeps, p-k, loci) reads them from here:

    * ``s = 0`` (a discrete root ``z = 1``, i.e. ``s = ln(1)/dt``): **0**. The limit of
      ``-Re(s)/|s|`` at the origin depends on the direction (``+-1`` along the real axis, 0
      along the imaginary one); a root at the origin neither grows nor decays, so it is
      neutral, like a root on the imaginary axis, and never counts as well damped.
    * ``s = -inf`` (a dead-beat discrete root ``z = 0``, :func:`discrete_to_continuous`):
      **1** (infinitely fast decay).

    Parameters
    ----------
    eigenvalues_s : array_like, complex
        Continuous eigenvalues (any shape) [1/s].

    Returns
    -------
    ndarray, float, same shape
        Damping ratio, positive for a decaying root, negative for a growing one, ``+-1`` for a
        real root; 0 for ``s = 0`` (neutral), 1 for ``s = -inf`` [-].

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.lti.tracking import damping_ratio, discrete_to_continuous
    >>> omega, zeta = 10.0, 0.05
    >>> s = -zeta * omega + 1j * omega * np.sqrt(1 - zeta**2)
    >>> print(f"{float(damping_ratio(s)):.6f}")
    0.050000
    >>> damping_ratio([0.0, -2.0, 3.0]).tolist()
    [0.0, 1.0, -1.0]
    >>> damping_ratio(discrete_to_continuous([1.0, 0.0], dt_s=0.01)).tolist()
    [0.0, 1.0]
    """
    s = np.asarray(eigenvalues_s, dtype=complex)
    magnitude = np.abs(s)
    with np.errstate(invalid="ignore", divide="ignore"):
        zeta = np.where(magnitude > 0, -s.real / np.where(magnitude > 0, magnitude, 1.0), 0.0)
    # A dead-beat discrete root maps to s = -inf: infinitely fast decay, damping ratio 1.
    return np.where(np.isinf(s.real) & (s.real < 0), 1.0, zeta)


def growth_rate_indicator(A, dt_s: float | None = None) -> float:
    """Largest growth rate of a state matrix: > 0 unstable, < 0 stable.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    dt_s : float or None
        Sample time for a discrete matrix [s]; ``None`` for a continuous one.

    Returns
    -------
    float
        ``max Re(s)`` with ``s = ln(z) / dt`` for discrete matrices, ``max Re(lambda)``
        for continuous ones [1/s].
    """
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise CaseError(f"A has shape {A.shape}; a square state matrix is required")
    eigenvalues = np.linalg.eigvals(A)
    if dt_s is None:
        return float(np.max(eigenvalues.real))
    radius = float(np.max(np.abs(eigenvalues)))
    return math.log(radius) / dt_s if radius > 0 else -math.inf


@dataclasses.dataclass(frozen=True)
class EigenBranches:
    """Eigenvalue branches followed across a parameter sweep.

    Attributes
    ----------
    parameter : ndarray, shape (n_values,)
        The swept parameter (airspeed [m/s], gain scale [-], ...).
    eigenvalues : ndarray, shape (n_values, n_branches), complex
        Eigenvalue of each branch at each parameter value; discrete (``z``) when ``dt_s`` is
        set, continuous (``s`` [1/s]) otherwise.
    eigenvectors : ndarray, shape (n_values, n_states, n_branches), complex or None
        Unit eigenvectors of the branches (``None`` if only eigenvalues were tracked).
    overlap : ndarray, shape (n_values, n_branches)
        Eigenvector overlap ``|v^H w|`` with the branch's previous value (1 in the first
        row; NaN where no eigenvectors were given) [-].
    by_distance : ndarray, shape (n_values, n_branches), bool
        Where the branch was continued by eigenvalue distance instead of eigenvector overlap.
    dt_s : float or None
        Sample time of discrete eigenvalues [s]; ``None`` for continuous ones.
    """

    parameter: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray | None
    overlap: np.ndarray
    by_distance: np.ndarray
    dt_s: float | None

    @property
    def n_branches(self) -> int:
        """Number of branches."""
        return self.eigenvalues.shape[1]

    @property
    def continuous_eigenvalues(self) -> np.ndarray:
        """Continuous eigenvalues ``s`` (``ln(z)/dt`` if discrete), (n_values, n_branches) [1/s]."""
        if self.dt_s is None:
            return self.eigenvalues
        return discrete_to_continuous(self.eigenvalues, self.dt_s)

    @property
    def frequency_rad_s(self) -> np.ndarray:
        """Natural frequency ``|s|`` of each branch, (n_values, n_branches) [rad/s]."""
        return natural_frequency_rad_s(self.continuous_eigenvalues)

    @property
    def damped_frequency_rad_s(self) -> np.ndarray:
        """Damped frequency ``|Im s|`` of each branch, (n_values, n_branches) [rad/s]."""
        return np.abs(self.continuous_eigenvalues.imag)

    @property
    def damping_ratio(self) -> np.ndarray:
        """Damping ratio ``-Re(s)/|s|`` of each branch, (n_values, n_branches) [-]."""
        return damping_ratio(self.continuous_eigenvalues)

    @property
    def growth_rate_1_s(self) -> np.ndarray:
        """Growth rate ``Re(s)`` of each branch, (n_values, n_branches) [1/s]."""
        return self.continuous_eigenvalues.real

    def first_instability(self, quantity: str = "growth_rate") -> tuple[float, int] | None:
        """Lowest parameter value at which a branch becomes unstable.

        Parameters
        ----------
        quantity : {"growth_rate", "damping_ratio"}
            Indicator interpolated to zero: the growth rate ``Re(s)`` crossing zero upward,
            or the damping ratio crossing zero downward.

        Returns
        -------
        (float, int) or None
            The interpolated parameter value and the branch index; ``None`` if no branch
            crosses within the sweep (or one is unstable from the start).
        """
        if quantity == "growth_rate":
            values, direction = self.growth_rate_1_s, "up"
        elif quantity == "damping_ratio":
            values, direction = self.damping_ratio, "down"
        else:
            raise CaseError(
                f"quantity = {quantity!r} is not known; choose 'growth_rate' or 'damping_ratio'"
            )
        best: tuple[float, int] | None = None
        for branch in range(self.n_branches):
            found = crossing(self.parameter, values[:, branch], level=0.0, direction=direction)
            if found is not None and (best is None or found < best[0]):
                best = (found, branch)
        return best

    def to_dataset(self):
        """The branches as an :class:`xarray.Dataset` (dimensions ``parameter``, ``branch``).

        Returns
        -------
        xarray.Dataset
            ``eigenvalue_real``, ``eigenvalue_imag``, ``frequency_rad_s``, ``damping_ratio``,
            ``growth_rate_1_s``, ``overlap``, ``by_distance``, with units in attributes.
        """
        # xarray (and pandas) only for this export: the layers that import lti for its
        # numerics (design, results' fits) do not pay for it at import
        import xarray as xr

        dims = ("parameter", "branch")
        kind = "z [-]" if self.dt_s is not None else "s [1/s]"
        return xr.Dataset(
            {
                "eigenvalue_real": (dims, self.eigenvalues.real, {"units": kind}),
                "eigenvalue_imag": (dims, self.eigenvalues.imag, {"units": kind}),
                "frequency_rad_s": (dims, self.frequency_rad_s, {"units": "rad/s"}),
                "damping_ratio": (dims, self.damping_ratio, {"units": "1"}),
                "growth_rate_1_s": (dims, self.growth_rate_1_s, {"units": "1/s"}),
                "overlap": (dims, self.overlap, {"units": "1"}),
                "by_distance": (dims, self.by_distance),
            },
            coords={"parameter": self.parameter, "branch": np.arange(self.n_branches)},
            attrs={"dt_s": float("nan") if self.dt_s is None else self.dt_s},
        )


def _eigen_decomposition(item, index: int) -> tuple[np.ndarray, np.ndarray | None]:
    """Eigenvalues and unit eigenvectors of one entry of the sweep."""
    if isinstance(item, tuple):
        if len(item) != 2:
            raise CaseError(
                f"systems[{index}] is a tuple of length {len(item)}; give "
                "(eigenvalues (n,), eigenvectors (n_states, n)) or a square matrix"
            )
        values = np.asarray(item[0], dtype=complex).ravel()
        vectors = None if item[1] is None else np.asarray(item[1], dtype=complex)
        if vectors is not None and (vectors.ndim != 2 or vectors.shape[1] != values.size):
            raise CaseError(
                f"systems[{index}] eigenvectors have shape {vectors.shape}; "
                f"(n_states, {values.size}) is required"
            )
    else:
        A = np.asarray(item)
        if A.ndim != 2 or A.shape[0] != A.shape[1]:
            raise CaseError(
                f"systems[{index}] has shape {A.shape}; a square state matrix is required"
            )
        if not np.all(np.isfinite(A)):
            raise CaseError(f"systems[{index}] contains non-finite entries; all must be finite")
        values, vectors = np.linalg.eig(A)
    if vectors is not None:
        norms = np.linalg.norm(vectors, axis=0)
        if np.any(norms == 0):
            raise CaseError(
                f"systems[{index}] has a zero eigenvector; eigenvectors must be nonzero"
            )
        vectors = vectors / norms
    return values, vectors


def _half_plane(values: np.ndarray) -> np.ndarray:
    """+1 / 0 / -1 for the upper half-plane, the real axis, the lower half-plane."""
    scale = np.maximum(np.abs(values), 1e-300)
    return np.where(values.imag > 1e-12 * scale, 1, np.where(values.imag < -1e-12 * scale, -1, 0))


def _initial_selection(
    values: np.ndarray,
    n_branches: int | None,
    select: Callable[[np.ndarray], np.ndarray] | None,
    discrete: bool,
) -> np.ndarray:
    """Indices of the eigenvalues at the first parameter value that start a branch."""
    n = values.size
    if select is not None:
        mask = np.asarray(select(values), dtype=bool)
        if mask.shape != (n,):
            raise CaseError(
                f"select returned shape {mask.shape}; a boolean mask of shape ({n},) is required"
            )
        indices = np.flatnonzero(mask)
        if indices.size == 0:
            raise CaseError("select kept no eigenvalue; it must keep at least one")
    else:
        indices = np.arange(n)
    if n_branches is not None:
        if not (isinstance(n_branches, int | np.integer) and 1 <= n_branches <= indices.size):
            raise CaseError(
                f"n_branches = {n_branches!r} is not allowed; give an integer in 1..{indices.size}"
            )
        # Dominant = least stable: nearest (or beyond) the unit circle / imaginary axis.
        key = -np.abs(values[indices]) if discrete else -values[indices].real
        order = np.argsort(key, kind="stable")
        indices = np.sort(indices[order[:n_branches]])
    return indices


def track_eigenvalues(
    systems: Sequence,
    parameter=None,
    *,
    dt_s: float | None = None,
    n_branches: int | None = None,
    select: Callable[[np.ndarray], np.ndarray] | None = None,
    min_overlap: float = 0.5,
) -> EigenBranches:
    """Follow eigenvalue branches across a sweep by eigenvector continuity.

    Parameters
    ----------
    systems : sequence, length n_values
        Per parameter value, either a square state matrix ``(n_states, n_states)`` (its
        eigen-decomposition is computed) or a tuple ``(eigenvalues (n,), eigenvectors
        (n_states, n))``; eigenvectors may be ``None`` to track by eigenvalue distance only.
        The number of eigenvalues may change along the sweep but must stay >= the number of
        branches.
    parameter : array_like, shape (n_values,), optional
        The swept parameter (default ``0, 1, 2, ...``).
    dt_s : float, optional
        Sample time when the matrices are discrete [s]; leave ``None`` for continuous ones.
        Only used to pick dominant branches and for the frequency/damping properties.
    n_branches : int, optional
        Track only this many branches: the least stable ones at the first parameter value
        (largest ``|z|`` for discrete, largest ``Re(s)`` for continuous) among those kept by
        ``select``.
    select : callable, optional
        ``select(eigenvalues (n,)) -> bool mask (n,)`` applied at the first parameter value,
        e.g. a frequency window. Without it (and without ``n_branches``) all are tracked.
    min_overlap : float
        Branches whose assigned eigenvector overlap falls below this value are re-assigned by
        distance to their linearly extrapolated eigenvalue [-], in ``[0, 1]``.

    Returns
    -------
    EigenBranches
        The branches, in the order of the eigenvalues chosen at the first parameter value.

    Notes
    -----
    Continuity of eigenvectors needs parameter steps small enough for the eigenvectors to
    change little (overlap well above ``min_overlap``); eigenvalues may move a lot. Near an
    exact coalescence (a defective matrix) the two merging eigenvectors become parallel, and
    the eigenvalue predictor decides.
    """
    if not isinstance(systems, Sequence) or isinstance(systems, str | bytes) or len(systems) == 0:
        raise CaseError("systems must be a non-empty sequence of matrices or eigen-decompositions")
    n_values = len(systems)
    if parameter is None:
        parameter_arr = np.arange(n_values, dtype=float)
    else:
        parameter_arr = np.asarray(parameter, dtype=float).ravel()
        if parameter_arr.size != n_values:
            raise CaseError(
                f"parameter has {parameter_arr.size} values and systems {n_values}; they must match"
            )
    if not (0.0 <= min_overlap <= 1.0):
        raise CaseError(f"min_overlap = {min_overlap!r} is not allowed; give a value in [0, 1]")
    if dt_s is not None:
        discrete_to_continuous(1.0, dt_s)  # validates dt_s

    values0, vectors0 = _eigen_decomposition(systems[0], 0)
    chosen = _initial_selection(values0, n_branches, select, dt_s is not None)
    n_b = chosen.size
    have_vectors = vectors0 is not None
    eigenvalues = np.empty((n_values, n_b), dtype=complex)
    overlap = np.full((n_values, n_b), np.nan)
    by_distance = np.zeros((n_values, n_b), dtype=bool)
    eigenvalues[0] = values0[chosen]
    vectors_out = None
    if have_vectors:
        vectors_out = np.empty((n_values, vectors0.shape[0], n_b), dtype=complex)
        vectors_out[0] = vectors0[:, chosen]
        overlap[0] = 1.0

    for k in range(1, n_values):
        values, vectors = _eigen_decomposition(systems[k], k)
        if values.size < n_b:
            raise CaseError(
                f"systems[{k}] has {values.size} eigenvalues; at least {n_b} (the number of "
                "branches) are required"
            )
        previous = eigenvalues[k - 1]
        predicted = 2.0 * previous - eigenvalues[k - 2] if k >= 2 else previous
        use_vectors = have_vectors and vectors is not None
        if use_vectors and vectors.shape[0] != vectors_out.shape[1]:
            raise CaseError(
                f"systems[{k}] has {vectors.shape[0]} states; the sweep started with "
                f"{vectors_out.shape[1]}: eigenvector tracking needs a fixed state size"
            )
        mismatch = (_half_plane(previous)[:, None] * _half_plane(values)[None, :]) < 0
        scale = max(float(np.max(np.abs(values))), 1e-300)
        distance = np.abs(predicted[:, None] - values[None, :]) / scale
        if use_vectors:
            ov = np.abs(vectors_out[k - 1].conj().T @ vectors)  # (n_b, n)
            cost = 1.0 - ov + _HALF_PLANE_PENALTY * mismatch
            rows, cols = scipy.optimize.linear_sum_assignment(cost)
            assignment = np.empty(n_b, dtype=int)
            assignment[rows] = cols
            weak = ov[np.arange(n_b), assignment] < min_overlap
            if np.any(weak):
                # Re-assign the weak branches among the columns not held by confident ones.
                free_cols = np.setdiff1d(np.arange(values.size), assignment[~weak])
                weak_rows = np.flatnonzero(weak)
                sub = (
                    distance[np.ix_(weak_rows, free_cols)]
                    + _HALF_PLANE_PENALTY * mismatch[np.ix_(weak_rows, free_cols)]
                )
                r2, c2 = scipy.optimize.linear_sum_assignment(sub)
                assignment[weak_rows[r2]] = free_cols[c2]
                by_distance[k, weak_rows] = True
            overlap[k] = ov[np.arange(n_b), assignment]
        else:
            rows, cols = scipy.optimize.linear_sum_assignment(
                distance + _HALF_PLANE_PENALTY * mismatch
            )
            assignment = np.empty(n_b, dtype=int)
            assignment[rows] = cols
            by_distance[k] = True
            have_vectors = False
            vectors_out = None
        eigenvalues[k] = values[assignment]
        if have_vectors:
            vectors_out[k] = vectors[:, assignment]
    return EigenBranches(
        parameter=parameter_arr,
        eigenvalues=eigenvalues,
        eigenvectors=vectors_out,
        overlap=overlap,
        by_distance=by_distance,
        dt_s=dt_s,
    )


def crossing(speeds, values, level: float = 0.0, direction: str = "any") -> float | None:
    """First parameter value at which a sampled curve crosses a level (linear interpolation).

    Parameters
    ----------
    speeds : array_like, shape (n,)
        Parameter values, strictly increasing (airspeed [m/s] or any other).
    values : array_like, shape (n,)
        The sampled indicator (damping ratio, growth rate, ...).
    level : float
        The level to cross (0 for the flutter boundary).
    direction : {"any", "down", "up"}
        Which crossings count: ``"down"`` from above to below ``level`` (damping ratio
        becoming negative), ``"up"`` from below to above (growth rate becoming positive).

    Returns
    -------
    float or None
        The interpolated parameter value of the first crossing, or ``None`` if there is none.
        A sample exactly at ``level`` with the right sign change around it is returned exactly.
    """
    x = np.asarray(speeds, dtype=float).ravel()
    f = np.asarray(values, dtype=float).ravel() - level
    if x.size != f.size or x.size < 2:
        raise CaseError(
            f"speeds ({x.size}) and values ({f.size}) must have the same length, at least 2"
        )
    if np.any(np.diff(x) <= 0):
        raise CaseError("speeds must be strictly increasing")
    if direction not in ("any", "down", "up"):
        raise CaseError(f"direction = {direction!r} is not known; choose 'any', 'down' or 'up'")
    finite = np.isfinite(f)
    for i in range(x.size - 1):
        if not (finite[i] and finite[i + 1]):
            continue
        a, b = f[i], f[i + 1]
        down = a > 0 >= b
        up = a < 0 <= b
        if (
            (direction == "down" and down)
            or (direction == "up" and up)
            or (direction == "any" and (down or up))
        ):
            if b == 0:
                return float(x[i + 1])
            return float(x[i] + (x[i + 1] - x[i]) * a / (a - b))
    return None


def sign_change_search(lo: float, hi: float, f_lo: float, f_hi: float, tol: float):
    """Bisect a bracket of a downward sign change, each value supplied by the caller.

    A generator, so that the caller decides how a value is computed (directly, or in rounds of
    a parallel map): it yields each midpoint and takes the function's value there through
    ``send``; a non-finite value ends the bisection. Its return value is the zero of the
    straight line through the final bracket's ends (their midpoint when the two values are
    equal). :func:`drive_search` runs it with a function.

    Parameters
    ----------
    lo, hi : float
        Bracket, ``lo < hi``, in the units of the parameter.
    f_lo, f_hi : float
        The function at ``lo`` (> 0) and at ``hi`` (<= 0).
    tol : float
        Bracket width at which the bisection stops, in the units of the parameter.

    Returns
    -------
    generator
        Yields floats, returns a float.

    Examples
    --------
    >>> from aeroservo.lti.tracking import drive_search, sign_change_search
    >>> search = sign_change_search(0.0, 2.0, 1.0, -3.0, tol=1e-9)
    >>> round(drive_search(search, lambda x: 1.0 - x * x), 6)
    1.0
    """
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        value = yield mid
        if not math.isfinite(value):
            break
        if value > 0:
            lo, f_lo = mid, value
        else:
            hi, f_hi = mid, value
    return float(lo + (f_lo / (f_lo - f_hi) if f_lo != f_hi else 0.5) * (hi - lo))


def drive_search(search, fn: Callable[[float], float]):
    """Run a search generator (:func:`sign_change_search`) with ``fn``; its return value.

    Examples
    --------
    >>> from aeroservo.lti.tracking import drive_search, sign_change_search
    >>> drive_search(sign_change_search(0.0, 1.0, 1.0, -1.0, tol=2.0), abs)
    0.5
    """
    try:
        x = next(search)
        while True:
            x = search.send(fn(x))
    except StopIteration as stop:
        return stop.value


@dataclasses.dataclass(frozen=True)
class BisectionResult:
    """A stability boundary bracketed by bisection.

    Attributes
    ----------
    speed : float
        Midpoint of the final bracket (the boundary estimate, within ``tol / 2``).
    stable_side : float
        Parameter value of the final bracket at which the system was stable.
    unstable_side : float
        Parameter value of the final bracket at which the system was unstable.
    n_evaluations : int
        Calls of the indicator made.
    """

    speed: float
    stable_side: float
    unstable_side: float
    n_evaluations: int


def _is_unstable(value) -> bool:
    if isinstance(value, bool | np.bool_):
        return bool(value)
    value = float(value)
    if not math.isfinite(value):
        raise SolverError(f"the stability indicator returned {value}; it must be finite")
    return value > 0.0


def bisect_speed(
    fn: Callable[[float], float | bool], lo: float, hi: float, tol: float = 0.1, max_iter: int = 200
) -> BisectionResult:
    """Bisect a stability indicator for the parameter value where stability changes.

    Parameters
    ----------
    fn : callable
        ``fn(speed) -> float or bool``: a float > 0 (or ``True``) means unstable, <= 0 (or
        ``False``) stable; e.g. :func:`growth_rate_indicator` of the model at that speed.
    lo, hi : float
        Bracket ends; ``fn`` must differ in stability at the two (either may be the stable
        one), in the units of the parameter.
    tol : float
        Width of the final bracket, > 0, in the units of the parameter.
    max_iter : int
        Most bisection steps.

    Returns
    -------
    BisectionResult
        The final bracket and its midpoint.
    """
    if not (math.isfinite(lo) and math.isfinite(hi) and lo != hi):
        raise CaseError(f"bracket ({lo!r}, {hi!r}) is not allowed; give two distinct finite values")
    if not (math.isfinite(tol) and tol > 0):
        raise CaseError(f"tol = {tol!r} is not allowed; give a finite value > 0")
    unstable_lo = _is_unstable(fn(lo))
    unstable_hi = _is_unstable(fn(hi))
    n_eval = 2
    if unstable_lo == unstable_hi:
        state = "unstable" if unstable_lo else "stable"
        raise CaseError(
            f"bracket ({lo!r}, {hi!r}) does not bracket a stability change: both ends are {state}"
        )
    stable, unstable = (hi, lo) if unstable_lo else (lo, hi)
    for _ in range(max_iter):
        if abs(unstable - stable) <= tol:
            break
        mid = 0.5 * (stable + unstable)
        n_eval += 1
        if _is_unstable(fn(mid)):
            unstable = mid
        else:
            stable = mid
    else:
        raise SolverError(f"bisection did not reach tol = {tol} in {max_iter} steps")
    return BisectionResult(
        speed=0.5 * (stable + unstable),
        stable_side=stable,
        unstable_side=unstable,
        n_evaluations=n_eval,
    )
