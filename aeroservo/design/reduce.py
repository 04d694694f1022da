r"""Reduction of a design plant: discrete balanced truncation, the unstable part exact.

The stable part of the design plant is balanced and truncated (SLICOT ``AB09MD`` with
``dico='D'`` through :func:`balanced_truncation`: ordered real Schur form, stable/unstable
split by a block-diagonalising Sylvester solve, square-root balancing of the stable part);
the unstable and marginal part (the fluttering pair above the flutter speed) is kept
exactly. The a-priori bound is

.. math:: \lVert G - G_r \rVert_\infty \le 2 \sum_{i > r_s} \sigma_i

(Hankel singular values of the stable part), and the order is the smallest whose bound is
below ``hankel_tol * sigma_1``.

Cost (measured, default mesh, 1103-state plant, 2 loaded cores): one ``AB09MD`` call about
15 s; choosing the order from the Hankel values needs them first, so the call is made with
a generous first order (``order_guess``) whose result carries all Hankel values, and
repeated only when that order does not meet the bound. A cheaper modal pre-truncation was
tried and rejected: the wake's eigenvector basis is so ill-conditioned that the rigorous
per-mode bound ``sum ||c_i|| ||b_i|| / (1 - |lambda_i|)`` is 1e5-1e9 times the Hankel norm
(115) -- no mode can be discarded with a bound that means anything.

Every design is certified on the full-order model anyway (:mod:`aeroservo.design.certificate`).

**Compensators** (:func:`reduce_controller`): the same route on a discrete compensator
``K(z) = C_d (zI - A_d)^-1 B_d + D_d`` (an LQG compensator has the order of its design plant):
its unstable and marginal part (``|z| >= 1``; an LQG compensator of a fluttering plant may
be unstable itself) kept exactly, its stable part balanced and truncated, ``D_d`` kept,
with the same bound ``||(K - K_r) W||_inf <= 2 sum sigma_discarded``, the inputs weighed by
their typical sizes ``W = diag(input_scale)`` (the LQG workflow: the sensor noise rms). The
bilinear map takes the unit circle onto the imaginary axis, so the bound holds unchanged for
the compensator's continuous form (inverse Tustin) at every frequency. slycot 0.7.1 wraps
AB09AD/BD/MD/ND only: no frequency-weighted (AB09ID) or closed-loop-aware method is
available, and every reduced compensator is certified on the full-order loops instead.
"""

from __future__ import annotations

import dataclasses
import math
import time
import warnings

import control as ct
import numpy as np
import slycot

from aeroservo.design.plant import DesignPlant
from aeroservo.errors import CaseError, SolverError
from aeroservo.lti.krylov import chain_krylov_prereduction

__all__ = [
    "ControllerReduction",
    "DesignReduction",
    "order_for_bound",
    "reduce_controller",
    "reduce_plant",
]

#: Plants of at least this many states are first projected onto a rational Krylov space
#: (:func:`aeroservo.lti.krylov.chain_krylov_prereduction`) and the projection is balanced
#: and truncated: a dense ``AB09MD`` of the full plant costs ``O(n^3)`` (more than 20 CPU
#: minutes for Goland's 5718-state plant at 124 m/s). The default lattice of the thesis
#: wing (about 1170 states) stays below it: its reductions are dense, as they always were.
PREREDUCE_MIN_STATES = 2000
#: The projection's largest error on its test grid, relative to the plant's peak gain:
#: a hundredth of the smallest ``hankel_tol`` the presets use (1e-3), so the projection
#: adds little to the truncation's bound (which is relative to the Hankel norm, itself at
#: least the peak gain).
PREREDUCE_TOL = 1e-5


@dataclasses.dataclass(frozen=True, eq=False, kw_only=True)
class _HankelBound:
    """What a balanced truncation's result reports of its bound (shared by the plant's and the
    compensator's reductions: ``full_order``, ``order``, ``n_unstable``, ``error_bound``,
    ``hankel_singular_values``, ``seconds``; keyword-only)."""

    full_order: int
    order: int
    n_unstable: int
    error_bound: float
    hankel_singular_values: np.ndarray
    seconds: float

    @property
    def relative_error_bound(self) -> float:
        """``error_bound / sigma_1``."""
        hsv = self.hankel_singular_values
        return self.error_bound / hsv[0] if hsv.size else 0.0

    def _bound_json(self) -> dict:
        hsv = self.hankel_singular_values
        return {
            "full_order": self.full_order,
            "order": self.order,
            "n_unstable": self.n_unstable,
            "error_bound": self.error_bound,
            "hankel_norm": float(hsv[0]) if hsv.size else None,
            "relative_error_bound": self.relative_error_bound,
        }


@dataclasses.dataclass(frozen=True, eq=False)
class DesignReduction(_HankelBound):
    """A reduced design plant and its error bound.

    Attributes
    ----------
    plant : DesignPlant
        The reduced plant (same signals and scales as the full one).
    full_order, order : int
        States of the full and of the reduced plant.
    n_unstable : int
        Unstable or marginal states kept exactly.
    error_bound : float
        ``2 sum`` of the discarded Hankel singular values: bound on ``||G - G_r||_inf``
        over all channels (scaled plant units).
    hankel_singular_values : ndarray
        Of the stable part, decreasing (``sigma_1`` = Hankel norm).
    seconds : float
        Wall time [s].
    """

    plant: DesignPlant
    #: the rational Krylov pre-reduction's measurements (``KrylovPrereduction.to_json()``)
    #: when the full plant was projected first (``PREREDUCE_MIN_STATES`` states or more),
    #: else None (the dense reduction of the full plant)
    prereduction: dict | None = None

    def to_json(self) -> dict:
        """Orders, bound and Hankel norm of the reduction, and its wall time [s]
        (``prereduction`` too when the plant was projected first).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
        >>> from aeroservo.design.reduce import reduce_plant
        >>> record = reduce_plant(plant, hankel_tol=1e-3).to_json()
        >>> record["full_order"], "seconds" in record
        (3, True)
        """
        extra = {} if self.prereduction is None else {"prereduction": self.prereduction}
        return {**self._bound_json(), "seconds": self.seconds, **extra}


def order_for_bound(hsv, tol: float, n_unstable: int = 0) -> int:
    """Smallest order whose balanced-truncation bound is ``<= tol * sigma_1``.

    Parameters
    ----------
    hsv : array_like, shape (n_s,)
        Hankel singular values of the stable part, decreasing.
    tol : float
        Relative bound, > 0.
    n_unstable : int
        Unstable states, always kept (added to the order).

    Returns
    -------
    int

    Examples
    --------
    Bounds ``2 sum sigma_discarded`` of orders 0..3: 12.22, 2.22, 0.22, 0.02.

    >>> from aeroservo.design.reduce import order_for_bound
    >>> order_for_bound([5.0, 1.0, 0.1, 0.01], tol=0.05)   # 0.22 <= 0.05 x 5
    2
    >>> order_for_bound([5.0, 1.0, 0.1, 0.01], tol=0.05, n_unstable=2)
    4
    """
    hsv = np.asarray(hsv, dtype=float)
    if hsv.size == 0:
        return int(n_unstable)
    tail = np.append(2.0 * np.cumsum(hsv[::-1])[::-1], 0.0)  # tail[r] = 2 sum_{i>=r}
    return int(n_unstable) + int(np.argmax(tail <= tol * hsv[0]))


def reduce_plant(
    plant: DesignPlant, *, hankel_tol: float = 1e-3, order_guess: int = 48
) -> DesignReduction:
    """Reduce a design plant (see the module notes).

    Parameters
    ----------
    plant : DesignPlant
    hankel_tol : float
        Allowed bound ``2 sum sigma_discarded`` relative to ``sigma_1``, in (0, 1).
    order_guess : int
        Order of the first SLICOT call. When it exceeds the order the Hankel values give,
        the result is truncated further (its stable block is balanced, so keeping its
        leading states *is* the balanced truncation of that order); when it is too low, the
        call is repeated at the right order.

    Returns
    -------
    DesignReduction

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.reduce import reduce_plant
    >>> red = reduce_plant(plant, hankel_tol=1e-3)
    >>> red.order <= plant.system.nstates
    True
    >>> bool(red.error_bound <= 1e-3 * red.hankel_singular_values[0])   # the a-priori bound
    True
    """
    if not (isinstance(hankel_tol, float) and 0.0 < hankel_tol < 1.0):
        raise CaseError(f"hankel_tol = {hankel_tol!r}: must be a float in (0, 1)")
    t0 = time.perf_counter()
    sys = plant.system
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    pre = None
    if sys.nstates >= PREREDUCE_MIN_STATES:
        pre = chain_krylov_prereduction(A, B, C, D, float(sys.dt), tol=PREREDUCE_TOL)
    if pre is not None:
        A, B, C, n_unstable = pre.A, pre.B, pre.C, pre.n_unstable
    else:
        n_unstable = int(np.count_nonzero(np.abs(np.linalg.eigvals(A)) >= 1.0))
    n = A.shape[0]
    first = min(n, max(int(order_guess), n_unstable))
    Ar, Br, Cr, hsv = _ab09md(A, B, C, first)
    target = order_for_bound(hsv, hankel_tol, n_unstable)
    if target > Ar.shape[0] and Ar.shape[0] < n:
        Ar, Br, Cr, hsv = _ab09md(A, B, C, min(target, n))
    elif target < Ar.shape[0]:
        Ar, Br, Cr = _truncate_balanced(Ar, Br, Cr, n_unstable, target - n_unstable)
    r_s = Ar.shape[0] - n_unstable
    bound = 2.0 * float(np.sum(hsv[r_s:]))
    if pre is not None:  # the projection's measured error on top of the truncation's bound
        bound += pre.relative_error * pre.peak_gain
    reduced = dataclasses.replace(
        plant,
        system=ct.ss(
            Ar,
            Br,
            Cr,
            D,
            sys.dt,
            inputs=list(sys.input_labels),
            outputs=list(sys.output_labels),
            name="design_plant_reduced",
        ),
        n_wing_states=Ar.shape[0],
    )
    return DesignReduction(
        plant=reduced,
        full_order=int(sys.nstates),
        order=Ar.shape[0],
        n_unstable=n_unstable,
        error_bound=bound,
        hankel_singular_values=np.asarray(hsv, dtype=float),
        seconds=time.perf_counter() - t0,
        prereduction=None if pre is None else pre.to_json(),
    )


def _ab09md(A, B, C, nr: int, full: bool = False):
    """One SLICOT AB09MD call (discrete, balancing square-root, stability boundary |z| = 1).

    Returns the reduced ``Ar, Br, Cr`` (unstable part exact) and the Hankel singular values
    of the stable part (``full``: and the stable part's order). SLICOT lowers ``nr`` to the
    minimal order when it is larger.
    """
    n, m, p = A.shape[0], B.shape[1], C.shape[0]
    args = [np.array(M, dtype=float, order="F") for M in (A, B, C)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", slycot.exceptions.SlycotResultWarning)
        try:
            nr_out, Ar, Br, Cr, ns, hsv = slycot.ab09md(
                "D", "B", "N", n, m, p, *args, alpha=1.0, nr=int(nr), tol=0.0
            )
        except slycot.exceptions.SlycotArithmeticError as exc:
            raise SolverError(f"SLICOT balanced truncation (AB09MD) failed: {exc}") from None
    k = int(nr_out)
    out = Ar[:k, :k].copy(), Br[:k].copy(), Cr[:, :k].copy(), np.asarray(hsv[: int(ns)])
    return (*out, int(ns)) if full else out


def _truncate_balanced(Ar, Br, Cr, n_unstable: int, r_s: int):
    """Keep the unstable block and the leading ``r_s`` states of the balanced stable block.

    AB09MD returns ``Ar = diag(A_u, A_s)`` with ``A_s`` balanced (square-root method,
    Gramians ``diag(sigma_1..sigma_nr)``), so its leading states are the balanced
    truncation of lower order.
    """
    keep = np.r_[np.arange(n_unstable), n_unstable + np.arange(r_s)]
    return Ar[np.ix_(keep, keep)].copy(), Br[keep].copy(), Cr[:, keep].copy()


@dataclasses.dataclass(frozen=True, eq=False)
class ControllerReduction(_HankelBound):
    """A reduced discrete compensator and its error bound.

    Attributes
    ----------
    controller : tuple
        Reduced discrete ``(A_d, B_d, C_d, D_d)``: the unstable block first, then the
        balanced stable states; ``D_d`` unchanged.
    dt_s : float
        The compensator's step [s].
    full_order, order : int
        States of the full and of the reduced compensator.
    n_unstable : int
        Unstable or marginal states (``|z| >= 1``) kept exactly.
    error_bound : float
        ``2 sum`` of the discarded Hankel singular values: bound on ``||(K - K_r) W||_inf``
        (largest singular value; ``W = diag(input_scale)``, the identity without one).
    hankel_singular_values : ndarray
        Of the stable part, decreasing.
    seconds : float
        Wall time [s].
    input_scale : tuple
        ``W``'s diagonal (sensor units).
    """

    controller: tuple
    dt_s: float
    input_scale: tuple = ()

    def to_json(self) -> dict:
        """Orders, bound, Hankel values and input scales of the reduction, JSON-compatible.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
        >>> from aeroservo.design.lqg import lqg_design
        >>> from aeroservo.design.reduce import reduce_controller
        >>> red = reduce_controller(*lqg_design(plant, [0.01]).controller, 0.005, order=2)
        >>> red.to_json()["order"], len(red.to_json()["hankel_singular_values"])
        (2, 3)
        """
        return {
            **self._bound_json(),
            "hankel_singular_values": self.hankel_singular_values.tolist(),
            "input_scale": list(self.input_scale),
            "seconds": self.seconds,
        }


def reduce_controller(
    Ad,
    Bd,
    Cd,
    Dd,
    dt_s: float,
    hankel_tol: float | None = None,
    order: int | None = None,
    input_scale=None,
) -> ControllerReduction:
    """Balanced truncation of a discrete compensator, its unstable part exact.

    Parameters
    ----------
    Ad, Bd, Cd, Dd : array_like
        The discrete compensator (``n x n``, ``n x n_y``, ``n_u x n``, ``n_u x n_y``).
    dt_s : float
        Its step [s], > 0.
    hankel_tol : float, optional
        The order is the smallest whose bound ``2 sum sigma_discarded`` is at most
        ``hankel_tol * sigma_1``, in (0, 1).
    order : int, optional
        Or the order itself (unstable states included), ``n_unstable <= order <= n``.
        Give exactly one of ``hankel_tol`` and ``order``.
    input_scale : array_like, optional
        A typical size of each input (sensor units), > 0: the compensator reduced is
        ``K(z) W``, ``W = diag(input_scale)``, and the bound holds for
        ``||(K - K_r) W||_inf``. Without it inputs of different units are weighed by their
        units (a root bending moment in N m beside accelerations: its gains are ~1e3
        times smaller than theirs, and its channel is truncated first).

    Returns
    -------
    ControllerReduction

    Examples
    --------
    The toy wing's 3-state LQG compensator to 2 states:

    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.lqg import lqg_design
    >>> from aeroservo.design.reduce import reduce_controller
    >>> red = reduce_controller(*lqg_design(plant, [0.01]).controller, plant.dt_s, order=2)
    >>> red.full_order, red.order
    (3, 2)
    """
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (Ad, Bd, Cd, Dd))
    n = Ad.shape[0]
    if Ad.shape != (n, n) or Bd.shape[0] != n or Cd.shape[1] != n:
        raise CaseError(
            f"controller shapes A {Ad.shape}, B {Bd.shape}, C {Cd.shape}: need A (n, n), "
            "B (n, n_y), C (n_u, n)"
        )
    if Dd.shape != (Cd.shape[0], Bd.shape[1]):
        raise CaseError(f"controller D shape {Dd.shape}: must be {(Cd.shape[0], Bd.shape[1])}")
    if not all(np.all(np.isfinite(M)) for M in (Ad, Bd, Cd, Dd)):
        raise CaseError("controller matrices: must be finite")
    if not (isinstance(dt_s, float | int) and math.isfinite(dt_s) and dt_s > 0):
        raise CaseError(f"dt_s = {dt_s!r}: must be a finite number > 0")
    if (hankel_tol is None) == (order is None):
        raise CaseError(f"hankel_tol = {hankel_tol!r}, order = {order!r}: give exactly one of them")
    if hankel_tol is not None and not (isinstance(hankel_tol, float) and 0.0 < hankel_tol < 1.0):
        raise CaseError(f"hankel_tol = {hankel_tol!r}: must be a float in (0, 1)")
    if order is not None and not (isinstance(order, int) and 0 <= order <= n):
        raise CaseError(f"order = {order!r}: must be an int in [0, {n}]")
    w = np.ones(Bd.shape[1]) if input_scale is None else np.asarray(input_scale, dtype=float)
    if w.shape != (Bd.shape[1],) or not np.all(np.isfinite(w) & (w > 0)):
        raise CaseError(
            f"input_scale = {np.ravel(w).tolist()}: one finite value > 0 per input ({Bd.shape[1]})"
        )
    t0 = time.perf_counter()
    Bd = Bd * w  # K W: the inputs in their typical sizes; undone on the reduced B below
    _, _, _, hsv, ns = _ab09md(Ad, Bd, Cd, n, full=True)
    n_unstable = n - ns
    if order is None:
        target = order_for_bound(hsv, hankel_tol, n_unstable)
    elif order < n_unstable:
        raise CaseError(
            f"order = {order}: the compensator has {n_unstable} unstable or marginal states, "
            f"all kept; allowed {n_unstable}..{n}"
        )
    else:
        target = order
    Ar, Br, Cr, hsv, _ = _ab09md(Ad, Bd, Cd, target, full=True)
    r_s = Ar.shape[0] - n_unstable
    return ControllerReduction(
        controller=(Ar, Br / w, Cr, Dd.copy()),
        dt_s=float(dt_s),
        full_order=n,
        order=Ar.shape[0],
        n_unstable=n_unstable,
        error_bound=2.0 * float(np.sum(hsv[r_s:])),
        hankel_singular_values=np.asarray(hsv, dtype=float),
        seconds=time.perf_counter() - t0,
        input_scale=tuple(float(x) for x in w),
    )
