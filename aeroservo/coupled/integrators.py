"""Fixed-step time integrators for ``y' = f(t, y)``: Hamming's predictor-corrector (and RK4).

The coupled aeroelastic model is marched with Hamming's fourth-order predictor-corrector
method (Luton 1991, section 4.4, after Carnahan, Luther & Wilkes 1969).  It needs the
right-hand side only at whole time steps, which is where the vortex-lattice loads exist:
a wake panel is shed per step, so there are no fractional-step loads.  Runge-Kutta 4 is
provided only as a reference for plain ODEs in tests; it refuses a right-hand side that
carries hidden state (see :class:`CarriedRhs`).

States are values.  ``start`` returns a history, ``step(history, rhs)`` returns a *new*
history whose ``current`` is the new :class:`StepState`; nothing is mutated, so a march can
be restarted from any saved history (checkpoints, linearisation, identification).

Order of right-hand-side evaluations in one Hamming step (``n_rhs = k + 1``)::

    predict y*  (4.27)  ->  modify y_0 = y* + 112/121 d_prev  (4.28)
    for j in 0..k-1:  f(t_{i+1}, y_j)  ->  correct y_{j+1}  (4.29)       # k evaluations
    d = y_k - y*;  y_{i+1} = y_k - 9/121 d  (4.30, 4.31)
    f(t_{i+1}, y_{i+1})        # final evaluation: the recorded loads, ``StepState.ydot``

The final evaluation is always the last call of ``rhs`` in a step; with a
:class:`CarriedRhs` it is the only call whose carried output (e.g. the advanced wake) is
kept in the new state.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from aeroservo.errors import CaseError, DivergenceError, SolverError

__all__ = [
    "StepState",
    "StepReport",
    "CarriedRhs",
    "Integrator",
    "Hamming",
    "HammingHistory",
    "RungeKutta4",
    "RK4History",
    "Trajectory",
    "INTEGRATORS",
    "get_integrator",
    "integrate",
    "HAMMING_MODIFIER",
    "HAMMING_FINAL",
]

#: Modifier weight of the previous step's corrector-predictor difference (thesis eq. 4.28
#: prints 112/9 e_i with e_i = 9/121 (y_c - y_p), i.e. 112/121 (y_c - y_p)).
HAMMING_MODIFIER = 112.0 / 121.0
#: Final correction weight (thesis eqs. 4.30-4.31): y_{i+1} = y_c - 9/121 (y_c - y_p).
HAMMING_FINAL = 9.0 / 121.0

Rhs = Callable[[float, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class StepState:
    """The solution at one whole time step."""

    #: Time [s].
    t: float
    #: State vector, shape (n_states,).
    y: np.ndarray
    #: ``f(t, y)`` evaluated at this very state (for Hamming: the final evaluation), shape
    #: (n_states,).
    ydot: np.ndarray
    #: Hidden, non-integrated state returned by a :class:`CarriedRhs` at its evaluation at
    #: ``(t, y)`` (e.g. the UVLM wake after shedding with these loads); ``None`` otherwise.
    carried: Any = None


@dataclass(frozen=True)
class StepReport:
    """Bookkeeping of the step that produced a history's current state.

    Attributes
    ----------
    n_rhs_evaluations : int
        Right-hand-side evaluations spent on this step (Hamming: corrector iterations + 1).
    corrector_iterations : int
        Corrector iterations done (0 for the start and for RK4).
    corrector_change : float
        Scaled size of the last corrector update, ``max_k |dy_k| / (atol + rtol |y_k|)``
        (dimensionless; <= 1 means converged); 0 when not applicable.
    converged : bool
        Whether the corrector (or the start iteration) met its tolerance.
    """

    n_rhs_evaluations: int
    corrector_iterations: int = 0
    corrector_change: float = 0.0
    converged: bool = True


@dataclass(frozen=True)
class CarriedRhs:
    """A right-hand side with hidden state carried from step to step.

    ``fn(t, y, carried_in) -> (ydot, carried_out)``.  ``carried_in`` is the ``carried`` of the
    state at the previous whole step; ``carried_out`` is kept only from the evaluation at an
    accepted state (the final evaluation of a step, or each start-up state's evaluation), so
    trial evaluations of the corrector never leak into the march.  This is how the coupled
    model passes the wake (a value) through the integrator without side effects.

    Parameters
    ----------
    fn : callable
        ``fn(t_s: float, y: ndarray (n,), carried_in) -> (ndarray (n,), carried_out)``.
    """

    fn: Callable[[float, np.ndarray, Any], tuple[np.ndarray, Any]]

    def __call__(self, t: float, y: np.ndarray, carried: Any) -> tuple[np.ndarray, Any]:
        return self.fn(t, y, carried)


def _as_carried(rhs: Rhs | CarriedRhs) -> Callable[[float, np.ndarray, Any], tuple[Any, Any]]:
    if isinstance(rhs, CarriedRhs):
        return rhs.fn
    if not callable(rhs):
        raise CaseError(f"rhs = {rhs!r} is not callable; pass rhs(t, y) -> ydot or a CarriedRhs")
    return lambda t, y, carried: (rhs(t, y), carried)


def _check_finite(values: np.ndarray, step: int, t: float, what: str) -> None:
    if not np.all(np.isfinite(values)):
        raise DivergenceError(
            f"{what} became non-finite at step {step} (t = {t:.6g} s)", step=step, cause="nan"
        )


def _evaluate(
    fn: Callable, t: float, y: np.ndarray, carried: Any, n_states: int, step: int
) -> tuple[np.ndarray, Any]:
    """One rhs evaluation with shape and finiteness checks."""
    ydot, carried_out = fn(t, y, carried)
    ydot = np.asarray(ydot, dtype=float)
    if ydot.shape != (n_states,):
        raise CaseError(
            f"rhs returned shape {ydot.shape} at t = {t:.6g} s; expected ({n_states},) like y"
        )
    _check_finite(ydot, step, t, "the state derivative")
    return ydot, carried_out


def _scaled_change(delta: np.ndarray, y: np.ndarray, rtol: float, atol: float) -> float:
    return float(np.max(np.abs(delta) / (atol + rtol * np.abs(y))))


def _validate_positive(name: str, value: float) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise CaseError(f"{name} = {value!r} is not a number; must be finite and > 0") from None
    if not (np.isfinite(value) and value > 0.0):
        raise CaseError(f"{name} = {value!r}; must be a finite number > 0")
    return value


def _validate_count(name: str, value: int, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise CaseError(f"{name} = {value!r}; must be an integer >= {minimum}")
    return int(value)


def _validate_y0(y0: Any) -> np.ndarray:
    y = np.array(y0, dtype=float, copy=True)
    if y.ndim != 1 or y.size == 0:
        raise CaseError(f"y0 has shape {y.shape}; must be a non-empty 1-D array (n_states,)")
    if not np.all(np.isfinite(y)):
        raise CaseError(f"y0 = {y!r} contains NaN or inf; must be finite")
    return y


class Integrator(abc.ABC):
    """Fixed-step integrator: ``start`` builds a history, ``step`` returns the next one.

    Template method: the public :meth:`step` validates and checks finiteness; subclasses
    write the scheme in :meth:`_advance`.

    Parameters
    ----------
    dt_s : float
        Time step [s], > 0.
    """

    name: ClassVar[str] = ""
    #: False for schemes with fractional-step stages, which cannot carry a UVLM wake.
    supports_carried: ClassVar[bool] = True

    def __init__(self, dt_s: float):
        self.dt_s = _validate_positive("dt_s", dt_s)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dt_s={self.dt_s!r})"

    def _check_rhs(self, rhs: Any) -> None:
        if isinstance(rhs, CarriedRhs) and not self.supports_carried:
            raise CaseError(
                f"integrator = {self.name!r} evaluates f at fractional steps and cannot carry "
                "hidden state (UVLM loads exist at whole steps only); use 'hamming'"
            )

    @abc.abstractmethod
    def start(self, t0_s: float, y0: np.ndarray, rhs: Rhs | CarriedRhs, *, carried: Any = None):
        """Build the initial history from ``y(t0_s) = y0``."""

    def step(self, history, rhs: Rhs | CarriedRhs):
        """Advance one step of ``dt_s``; returns a new history (``history`` is unchanged).

        Parameters
        ----------
        history : history object returned by :meth:`start` or :meth:`step`
            The previous states the scheme needs.
        rhs : callable or CarriedRhs
            ``rhs(t_s, y) -> ydot`` with ``y, ydot`` of shape (n_states,).

        Returns
        -------
        history
            New history; ``.current`` is the new :class:`StepState` and ``.report`` its
            :class:`StepReport`.

        Raises
        ------
        DivergenceError
            If the state or its derivative becomes NaN or inf (``cause="nan"``).
        """
        self._check_rhs(rhs)
        new = self._advance(history, _as_carried(rhs))
        _check_finite(new.current.y, new.step_index, new.current.t, "the state")
        return new

    @abc.abstractmethod
    def _advance(self, history, fn):
        """The scheme proper (no validation)."""


# --------------------------------------------------------------------------------------
# Hamming


@dataclass(frozen=True)
class HammingHistory:
    """What Hamming's method carries between steps.

    Attributes
    ----------
    states : tuple of StepState
        The last (up to) four accepted states, oldest first; ``states[-1]`` is current.
    step_index : int
        Index of ``states[-1]`` (0 at ``t0_s``).
    t0_s : float
        Initial time [s]; step times are ``t0_s + index * dt_s`` (no accumulated round-off).
    dt_s : float
        Time step the history was built with [s].
    pc_difference : ndarray, shape (n_states,)
        ``y_c - y_p`` (final corrector minus predictor) of the step that produced
        ``states[-1]``; zero after the start.  Used by the modifier (4.28) of the next step.
    report : StepReport
        Bookkeeping of the step (or of the whole start) that produced ``states[-1]``.
    """

    states: tuple[StepState, ...]
    step_index: int
    t0_s: float
    dt_s: float
    pc_difference: np.ndarray
    report: StepReport = field(default_factory=lambda: StepReport(0))

    @property
    def current(self) -> StepState:
        """The newest state."""
        return self.states[-1]

    @property
    def corrected(self) -> np.ndarray:
        """Final corrector iterate ``y_c`` of the last step, shape (n_states,)."""
        return self.current.y + HAMMING_FINAL * self.pc_difference

    def to_arrays(self) -> dict[str, np.ndarray]:
        """Plain arrays for a checkpoint (``carried`` is not included: save it separately).

        Returns
        -------
        dict
            ``hamming_t_s`` (4,), ``hamming_y`` (4, n), ``hamming_ydot`` (4, n),
            ``hamming_pc_difference`` (n,), ``hamming_scalars`` (3,) = (step_index, t0_s, dt_s).
        """
        return {
            "hamming_t_s": np.array([s.t for s in self.states]),
            "hamming_y": np.stack([s.y for s in self.states]),
            "hamming_ydot": np.stack([s.ydot for s in self.states]),
            "hamming_pc_difference": np.array(self.pc_difference, dtype=float),
            "hamming_scalars": np.array([self.step_index, self.t0_s, self.dt_s], dtype=float),
        }

    @classmethod
    def from_arrays(
        cls, arrays: dict[str, np.ndarray], carried: tuple[Any, ...] | None = None
    ) -> HammingHistory:
        """Rebuild a history saved with :meth:`to_arrays` (bit-identical continuation).

        Parameters
        ----------
        arrays : dict
            As returned by :meth:`to_arrays` (other keys are ignored).
        carried : tuple of 4 objects, optional
            The hidden state of each of the four states, oldest first.
        """
        try:
            t_s = np.asarray(arrays["hamming_t_s"], dtype=float)
            y = np.asarray(arrays["hamming_y"], dtype=float)
            ydot = np.asarray(arrays["hamming_ydot"], dtype=float)
            difference = np.asarray(arrays["hamming_pc_difference"], dtype=float)
            step_index, t0_s, dt_s = np.asarray(arrays["hamming_scalars"], dtype=float)
        except (KeyError, ValueError) as exc:
            raise CaseError(f"arrays do not hold a Hamming history ({exc})") from None
        if (
            y.ndim != 2
            or y.shape[0] != 4
            or ydot.shape != y.shape
            or t_s.shape != (4,)
            or difference.shape != (y.shape[1],)
        ):
            raise CaseError(f"Hamming history arrays have inconsistent shapes {y.shape}")
        carried = (None,) * 4 if carried is None else tuple(carried)
        if len(carried) != 4:
            raise CaseError(f"carried has {len(carried)} entries; expected 4 (oldest first)")
        states = tuple(
            StepState(t=float(t_s[k]), y=y[k].copy(), ydot=ydot[k].copy(), carried=carried[k])
            for k in range(4)
        )
        return cls(
            states=states,
            step_index=int(step_index),
            t0_s=float(t0_s),
            dt_s=float(dt_s),
            pc_difference=difference.copy(),
        )


_START_METHODS = ("block", "thesis")
#: Sweeps remembered by the Anderson mixing of the block start.
_ANDERSON_MEMORY = 10
#: Fourth-order block start: y_k = y_0 + h * sum_j w_kj f_j, j = 0..3 (quadratures of the
#: cubic through f_0..f_3; rows k = 1, 2 (Simpson), 3 (Simpson's 3/8)).
_BLOCK_START_WEIGHTS = np.array(
    [
        [9.0 / 24.0, 19.0 / 24.0, -5.0 / 24.0, 1.0 / 24.0],
        [1.0 / 3.0, 4.0 / 3.0, 1.0 / 3.0, 0.0],
        [3.0 / 8.0, 9.0 / 8.0, 9.0 / 8.0, 3.0 / 8.0],
    ]
)


class Hamming(Integrator):
    r"""Hamming's fourth-order predictor-corrector method (thesis eqs. 4.27-4.32).

    Parameters
    ----------
    dt_s : float
        Time step [s], > 0.
    max_corrector_iterations : int
        Most corrector passes (4.29) per step, >= 1.  The thesis uses one or two; default 2.
    min_corrector_iterations : int
        Fewest corrector passes, 1 <= min <= max.  Setting ``min = max`` gives a fixed
        number of passes and hence a fixed stability limit (see docs/integrator.md:
        ``omega dt < 0.274`` with one pass, ``< 0.783`` with two, ``< 1.086`` converged).
    corrector_tol : float
        Relative tolerance on the corrector update: iterate while
        ``max_k |y_{j+1,k} - y_{j,k}| / (corrector_atol + corrector_tol |y_{j+1,k}|) > 1``.
    corrector_atol : float or None
        Absolute part of the tolerance, in the units of each state; default ``corrector_tol``.
    require_corrector_convergence : bool
        If True, a step whose corrector is not within tolerance after
        ``max_corrector_iterations`` raises :class:`~aeroservo.errors.SolverError`; if False
        (thesis practice) the step is accepted and ``report.converged`` is False.
    start : {"block", "thesis"}
        Start-up for the first three steps.  ``"block"`` (default): the thesis Taylor
        formulas (4.32) as a first guess, then fixed-point sweeps of a fourth-order block
        method until converged — keeps the global fourth order.  ``"thesis"``: eqs. 4.32
        exactly, with the implicit first formula iterated to convergence — only second
        order globally (kept to reproduce the thesis).
    start_tol : float
        Relative (and absolute) tolerance of the start iteration.
    max_start_iterations : int
        Most start sweeps; exceeding it raises :class:`~aeroservo.errors.SolverError`.

    Notes
    -----
    With ``h = dt_s`` and ``f_i = f(t_i, y_i)``:

    .. math::

        y^*_{i+1} &= y_{i-3} + \tfrac43 h (2 f_i - f_{i-1} + 2 f_{i-2})            \\
        y_{i+1,0} &= y^*_{i+1} + \tfrac{112}{121} (y_c - y_p)_i                     \\
        y_{i+1,j+1} &= \tfrac18 [9 y_i - y_{i-2} + 3h (f(t_{i+1}, y_{i+1,j}) + 2 f_i - f_{i-1})] \\
        y_{i+1} &= y_c - \tfrac{9}{121} (y_c - y^*_{i+1}),\quad y_c = y_{i+1,k}

    The block start solves, for ``y_1, y_2, y_3`` together,

    .. math::

        y_1 &= y_0 + \tfrac{h}{24} (9 f_0 + 19 f_1 - 5 f_2 + f_3) \\
        y_2 &= y_0 + \tfrac{h}{3} (f_0 + 4 f_1 + f_2) \\
        y_3 &= y_0 + \tfrac{3h}{8} (f_0 + 3 f_1 + 3 f_2 + f_3)

    (quadratures of the cubic through ``f_0..f_3``, local error O(h^5)), by Anderson-
    accelerated sweeps that evaluate ``f_1, f_2, f_3`` in time order; each sweep is a
    complete pass through the three steps, so a :class:`CarriedRhs` replays its hidden
    state from ``t0``.

    References
    ----------
    R. W. Hamming, "Stable predictor-corrector methods for ordinary differential
    equations", J. ACM 6 (1959) 37-47.  B. Carnahan, H. A. Luther, J. O. Wilkes, *Applied
    Numerical Methods*, Wiley 1969.  J. A. Luton, MS thesis, Virginia Tech 1991, sec. 4.4.
    """

    name = "hamming"

    def __init__(
        self,
        dt_s: float,
        *,
        max_corrector_iterations: int = 2,
        min_corrector_iterations: int = 1,
        corrector_tol: float = 1e-6,
        corrector_atol: float | None = None,
        require_corrector_convergence: bool = False,
        start: str = "block",
        start_tol: float = 1e-12,
        max_start_iterations: int = 50,
    ):
        super().__init__(dt_s)
        self.max_corrector_iterations = _validate_count(
            "max_corrector_iterations", max_corrector_iterations, 1
        )
        self.min_corrector_iterations = _validate_count(
            "min_corrector_iterations", min_corrector_iterations, 1
        )
        if self.min_corrector_iterations > self.max_corrector_iterations:
            raise CaseError(
                f"min_corrector_iterations = {min_corrector_iterations!r}; must be <= "
                f"max_corrector_iterations = {max_corrector_iterations!r}"
            )
        self.corrector_tol = _validate_positive("corrector_tol", corrector_tol)
        self.corrector_atol = (
            self.corrector_tol
            if corrector_atol is None
            else _validate_positive("corrector_atol", corrector_atol)
        )
        self.require_corrector_convergence = bool(require_corrector_convergence)
        if start not in _START_METHODS:
            raise CaseError(f"start = {start!r}; choose from {list(_START_METHODS)}")
        self.start_method = start
        self.start_tol = _validate_positive("start_tol", start_tol)
        self.max_start_iterations = _validate_count("max_start_iterations", max_start_iterations, 1)

    # -- start ---------------------------------------------------------------------------

    def start(
        self, t0_s: float, y0: np.ndarray, rhs: Rhs | CarriedRhs, *, carried: Any = None
    ) -> HammingHistory:
        """Compute the first three steps; returns a history with four states.

        Parameters
        ----------
        t0_s : float
            Initial time [s].
        y0 : array_like, shape (n_states,)
            Initial state (finite).
        rhs : callable or CarriedRhs
            ``rhs(t_s, y) -> ydot``.
        carried : object
            Hidden state before the evaluation at ``t0_s`` (only for a :class:`CarriedRhs`).

        Returns
        -------
        HammingHistory
            States at ``t0_s + k dt_s``, k = 0..3; ``report`` counts the start's evaluations.

        Raises
        ------
        SolverError
            If the start iteration does not converge (``dt_s`` too large for the dynamics).
        """
        self._check_rhs(rhs)
        t0 = float(t0_s)
        if not np.isfinite(t0):
            raise CaseError(f"t0_s = {t0_s!r}; must be finite")
        y0 = _validate_y0(y0)
        fn = _as_carried(rhs)
        n = y0.size
        h = self.dt_s
        times = t0 + h * np.arange(4)
        f0, c0 = _evaluate(fn, t0, y0, carried, n, 0)
        n_eval = 1
        rtol = atol = self.start_tol

        # Thesis eqs. 4.32.  "thesis": the implicit first formula iterated to convergence;
        # "block": f_0 in place of f_1 (a guess only: the block sweeps below converge it).
        y1 = y0 + h * f0
        if self.start_method == "thesis":
            for _ in range(self.max_start_iterations):
                f1, _ = _evaluate(fn, times[1], y1, c0, n, 1)
                n_eval += 1
                y1_new = y0 + h * f1
                change = _scaled_change(y1_new - y1, y1_new, rtol, atol)
                y1 = y1_new
                if change <= 1.0:
                    break
            else:
                raise SolverError(
                    f"Hamming start: implicit first step did not converge in "
                    f"{self.max_start_iterations} iterations; reduce dt_s = {h:g} s"
                )
        f1, c1 = _evaluate(fn, times[1], y1, c0, n, 1)
        n_eval += 1
        y2 = 4.0 / 3.0 * y1 - 1.0 / 3.0 * y0 + (4.0 / 3.0 * f1 - 2.0 / 3.0 * f0) * h
        f2, c2 = _evaluate(fn, times[2], y2, c1, n, 2)
        y3 = 4.0 / 3.0 * y2 - 1.0 / 3.0 * y1 + (4.0 / 3.0 * f2 - 2.0 / 3.0 * f1) * h
        f3, c3 = _evaluate(fn, times[3], y3, c2, n, 3)
        n_eval += 2
        ys = [y0, y1, y2, y3]
        fs = [f0, f1, f2, f3]
        cs = [c0, c1, c2, c3]

        if self.start_method == "block":
            ys, fs, cs, n_sweeps = self._block_start(fn, times, ys, fs, cs)
            n_eval += 3 * n_sweeps

        for k in range(1, 4):
            _check_finite(ys[k], k, times[k], "the state")
        states = tuple(
            StepState(t=float(times[k]), y=ys[k], ydot=fs[k], carried=cs[k]) for k in range(4)
        )
        return HammingHistory(
            states=states,
            step_index=3,
            t0_s=t0,
            dt_s=h,
            pc_difference=np.zeros(n),
            report=StepReport(n_rhs_evaluations=n_eval),
        )

    def _block_start(self, fn, times, ys, fs, cs):
        """Solve the block start equations by Anderson-accelerated fixed-point sweeps.

        The plain sweep ``Y <- y_0 + h W [f_0, f(Y)]`` contracts by ``0.70 |h lambda|`` per
        sweep (spectral radius of the weights); Anderson mixing (Walker & Ni 2011) of the
        last ``_ANDERSON_MEMORY`` sweeps makes it converge in a few sweeps and beyond
        ``|h lambda| = 1.4``.  Every sweep evaluates ``f_1, f_2, f_3`` in time order at the
        current iterate, so the accepted states' ``ydot`` and ``carried`` belong to them.
        """
        h = self.dt_s
        n = ys[0].size
        y0 = ys[0]
        rtol = atol = self.start_tol
        iterate = np.concatenate(ys[1:])
        residuals: list[np.ndarray] = []
        images: list[np.ndarray] = []
        for sweep in range(1, self.max_start_iterations + 1):
            image = np.concatenate(
                [y0 + h * (_BLOCK_START_WEIGHTS[k] @ np.stack(fs)) for k in range(3)]
            )
            residual = image - iterate
            if _scaled_change(residual, image, rtol, atol) <= 1.0:
                return ys, fs, cs, sweep - 1
            residuals.append(residual)
            images.append(image)
            if len(residuals) > _ANDERSON_MEMORY + 1:
                residuals.pop(0)
                images.pop(0)
            if len(residuals) > 1:
                d_residual = np.diff(np.array(residuals), axis=0).T
                d_image = np.diff(np.array(images), axis=0).T
                gamma = np.linalg.lstsq(d_residual, residual, rcond=None)[0]
                iterate = image - d_image @ gamma
            else:
                iterate = image
            for k in range(1, 4):
                ys[k] = iterate[(k - 1) * n : k * n].copy()
                _check_finite(ys[k], k, times[k], "the state")
                fs[k], cs[k] = _evaluate(fn, times[k], ys[k], cs[k - 1], n, k)
        raise SolverError(
            f"Hamming start: block iteration did not converge in {self.max_start_iterations} "
            f"sweeps; reduce dt_s = {h:g} s"
        )

    # -- step ----------------------------------------------------------------------------

    def _advance(self, history: HammingHistory, fn) -> HammingHistory:
        if not isinstance(history, HammingHistory) or len(history.states) != 4:
            raise CaseError(
                f"history = {type(history).__name__}; Hamming.step needs the HammingHistory "
                "returned by Hamming.start or Hamming.step"
            )
        if history.dt_s != self.dt_s:
            raise CaseError(
                f"history.dt_s = {history.dt_s!r} differs from this integrator's "
                f"dt_s = {self.dt_s!r}; a fixed-step history cannot change its step"
            )
        h = self.dt_s
        s3, s2, s1, s0 = history.states  # y_{i-3}, y_{i-2}, y_{i-1}, y_i
        i_new = history.step_index + 1
        t_new = history.t0_s + i_new * h
        n = s0.y.size

        predicted = s3.y + (4.0 / 3.0) * h * (2.0 * s0.ydot - s1.ydot + 2.0 * s2.ydot)
        iterate = predicted + HAMMING_MODIFIER * history.pc_difference
        # part of the corrector that does not depend on the new state
        known = 9.0 * s0.y - s2.y + 3.0 * h * (2.0 * s0.ydot - s1.ydot)
        change = np.inf
        iterations = 0
        for iterations in range(1, self.max_corrector_iterations + 1):  # noqa: B007
            f_trial, _ = _evaluate(fn, t_new, iterate, s0.carried, n, i_new)
            corrected = (known + 3.0 * h * f_trial) / 8.0
            change = _scaled_change(
                corrected - iterate, corrected, self.corrector_tol, self.corrector_atol
            )
            iterate = corrected
            _check_finite(iterate, i_new, t_new, "the state")
            if change <= 1.0 and iterations >= self.min_corrector_iterations:
                break
        converged = change <= 1.0
        if not converged and self.require_corrector_convergence:
            raise SolverError(
                f"Hamming corrector not within corrector_tol = {self.corrector_tol:g} after "
                f"max_corrector_iterations = {self.max_corrector_iterations} at step {i_new} "
                f"(scaled change {change:.3g})"
            )
        difference = iterate - predicted
        y_new = iterate - HAMMING_FINAL * difference
        _check_finite(y_new, i_new, t_new, "the state")
        f_new, carried_new = _evaluate(fn, t_new, y_new, s0.carried, n, i_new)
        new_state = StepState(t=t_new, y=y_new, ydot=f_new, carried=carried_new)
        return HammingHistory(
            states=(s2, s1, s0, new_state),
            step_index=i_new,
            t0_s=history.t0_s,
            dt_s=h,
            pc_difference=difference,
            report=StepReport(
                n_rhs_evaluations=iterations + 1,
                corrector_iterations=iterations,
                corrector_change=float(change),
                converged=bool(converged),
            ),
        )


# --------------------------------------------------------------------------------------
# RK4 (test reference only)


@dataclass(frozen=True)
class RK4History:
    """History of the single-step RK4 scheme: only the current state.

    Attributes
    ----------
    states : tuple of StepState
        One state.
    step_index : int
        Index of the state (0 at ``t0_s``).
    t0_s, dt_s : float
        Initial time and step [s].
    report : StepReport
        Bookkeeping of the last step.
    """

    states: tuple[StepState, ...]
    step_index: int
    t0_s: float
    dt_s: float
    report: StepReport = field(default_factory=lambda: StepReport(0))

    @property
    def current(self) -> StepState:
        """The newest state."""
        return self.states[-1]


class RungeKutta4(Integrator):
    """Classical fourth-order Runge-Kutta: a *test reference for plain ODEs only*.

    It evaluates ``f`` at half steps.  The coupled UVLM model must not use it: loads exist
    only at whole steps (one wake row is shed per step), so it refuses a
    :class:`CarriedRhs`.

    Parameters
    ----------
    dt_s : float
        Time step [s], > 0.
    """

    name = "rk4"
    supports_carried = False

    def start(self, t0_s: float, y0: np.ndarray, rhs: Rhs, *, carried: Any = None) -> RK4History:
        """Initial history (one rhs evaluation for ``ydot``)."""
        self._check_rhs(rhs)
        t0 = float(t0_s)
        y0 = _validate_y0(y0)
        f0, _ = _evaluate(_as_carried(rhs), t0, y0, None, y0.size, 0)
        return RK4History(
            states=(StepState(t=t0, y=y0, ydot=f0),),
            step_index=0,
            t0_s=t0,
            dt_s=self.dt_s,
            report=StepReport(1),
        )

    def _advance(self, history: RK4History, fn) -> RK4History:
        if not isinstance(history, RK4History):
            raise CaseError(
                f"history = {type(history).__name__}; RungeKutta4.step needs an RK4History"
            )
        h = self.dt_s
        s = history.current
        n = s.y.size
        i_new = history.step_index + 1
        t_new = history.t0_s + i_new * h
        k1 = s.ydot
        k2, _ = _evaluate(fn, s.t + h / 2, s.y + h / 2 * k1, None, n, i_new)
        k3, _ = _evaluate(fn, s.t + h / 2, s.y + h / 2 * k2, None, n, i_new)
        k4, _ = _evaluate(fn, t_new, s.y + h * k3, None, n, i_new)
        y_new = s.y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        _check_finite(y_new, i_new, t_new, "the state")
        f_new, _ = _evaluate(fn, t_new, y_new, None, n, i_new)
        return RK4History(
            states=(StepState(t=t_new, y=y_new, ydot=f_new),),
            step_index=i_new,
            t0_s=history.t0_s,
            dt_s=h,
            report=StepReport(n_rhs_evaluations=4),
        )


# --------------------------------------------------------------------------------------
# registry and driver

INTEGRATORS: dict[str, type[Integrator]] = {"hamming": Hamming, "rk4": RungeKutta4}


def get_integrator(name: str | type[Integrator]) -> type[Integrator]:
    """Integrator class from a registry name (or the class itself).

    Raises
    ------
    CaseError
        For an unknown name (the message lists the choices).
    """
    if isinstance(name, type) and issubclass(name, Integrator):
        return name
    try:
        return INTEGRATORS[name]
    except (KeyError, TypeError):
        raise CaseError(f"integrator = {name!r}; choose from {sorted(INTEGRATORS)}") from None


@dataclass(frozen=True)
class Trajectory:
    """A fixed-step march.

    Attributes
    ----------
    t_s : ndarray, shape (n_steps + 1,)
        Times [s].
    y : ndarray, shape (n_steps + 1, n_states)
        States.
    ydot : ndarray, shape (n_steps + 1, n_states)
        Derivatives at the states.
    n_rhs_evaluations : int
        Total right-hand-side evaluations.
    history : history object
        The final history (to continue the march).
    """

    t_s: np.ndarray
    y: np.ndarray
    ydot: np.ndarray
    n_rhs_evaluations: int
    history: Any


def integrate(
    integrator: Integrator,
    rhs: Rhs | CarriedRhs,
    t0_s: float,
    y0: np.ndarray,
    n_steps: int,
    *,
    carried: Any = None,
) -> Trajectory:
    """March ``n_steps`` fixed steps from ``y(t0_s) = y0``.

    Parameters
    ----------
    integrator : Integrator
        A configured integrator (``Hamming(dt_s)``, ...).
    rhs : callable or CarriedRhs
        ``rhs(t_s, y) -> ydot``.
    t0_s : float
        Initial time [s].
    y0 : array_like, shape (n_states,)
        Initial state.
    n_steps : int
        Number of steps, >= 0 (Hamming's start is three steps; fewer are cut from it).
    carried : object
        Initial hidden state for a :class:`CarriedRhs`.

    Returns
    -------
    Trajectory
    """
    n_steps = _validate_count("n_steps", n_steps, 0)
    history = integrator.start(t0_s, y0, rhs, carried=carried)
    states = list(history.states)
    n_eval = history.report.n_rhs_evaluations
    while len(states) < n_steps + 1:
        history = integrator.step(history, rhs)
        states.append(history.current)
        n_eval += history.report.n_rhs_evaluations
    states = states[: n_steps + 1]
    return Trajectory(
        t_s=np.array([s.t for s in states]),
        y=np.stack([s.y for s in states]),
        ydot=np.stack([s.ydot for s in states]),
        n_rhs_evaluations=n_eval,
        history=history,
    )
