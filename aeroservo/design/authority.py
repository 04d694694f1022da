r"""What the control surfaces can do against a slow gust: the quasi-static authority.

In a gust much slower than the wing's modes (the von Kármán field's energy lies below
``V / L``; at 0.8 x the flutter speed and ``L = 100 m`` that is ~0.7 rad/s against a first
bending mode near 10 rad/s), the wing follows its static aeroelastic response. With the
static gains of a wing model (``G(1)`` of the discrete model: ``C (I - A)^{-1} B + D``),
a steady gust ``w`` and a steady aileron deflection ``delta`` give

.. math::

    M = a_M \delta + g_M w, \qquad \theta = a_\theta \delta + g_\theta w

(``M`` the root bending moment, ``theta`` the tip twist). Cutting ``M`` by a fraction ``r``
needs ``delta = -r (g_M / a_M) w`` and leaves the twist ``(g_theta - r c) w`` with
``c = g_M a_theta / a_M``. The twist does not rise for ``0 <= r <= 2 g_theta / c`` when
``g_theta / c > 0``, and rises for every ``r > 0`` otherwise -- a limit of the surface, not of
the controller: no law, however designed, alleviates the slow part of the root bending
moment without the twist this formula gives. The design report states it beside the gust
requirements (docs/design.md, "Gust alleviation").

Several surfaces (:func:`surface_authority`): with ``m`` surfaces the steady deflections are
a vector ``delta = d w`` and the gains rows ``a_M``, ``a_theta`` (one entry per surface):

.. math::

    M = (g_M + a_M \cdot d)\, w, \qquad \theta = (g_\theta + a_\theta \cdot d)\, w .

The combinations that leave the twist unchanged are the null space of the tip-twist row
``a_theta^T`` (dimension ``m - 1``: none with one surface); along it the root bending moment
moves by ``a_M . d``, so a second surface with another ratio ``a_M / a_theta`` cuts the slow
moment with no twist at all. How far is set by the limits: a deflection following a 1-cos
gust of peak ``U`` and gradient ``H`` quasi-statically peaks at ``|d_j| U`` and moves at up to
``|d_j| U pi V / (2 H)``, so ``|d_j| <= b_j = min(delta_max_j / U, rate_max_j 2 H /
(pi V U))``; judged at the 107 m gradient's design gust (the slowest, the strongest: CS
25.341(a)). The largest cut ``r = -(a_M . d) / g_M`` over that polytope (box ∩ null space;
or box ∩ the slab ``|g_theta + a_theta . d| <= |g_theta|`` where the twist may fall) is a
linear programme whose optimum is at a vertex: every vertex is enumerated (m - 1 box faces
and one twist face, or a box corner inside the slab), exact and cheap for a handful of
surfaces. A cut past 100 % is not asked for: the full cut's combination is reported instead.

What the aileron can do to one mode: the modal authority. For a discrete design plant
``x+ = A x + B_u u``, ``y = C_y x + D_yu u`` and a static gain row ``u = K y``, an open-loop
eigenvalue ``z`` (right and left eigenvectors ``v``, ``w``) moves to first order by

.. math::

    \delta z = \sum_j K_j \frac{(w^H B_u)(C_{y,j} v)}{w^H v}, \qquad
    \delta s = \delta z / (z\,\Delta t)

so ``r_j = ds/dK_j`` [1/s per unit gain] is the authority of the aileron through sensor ``j``
on that mode: its magnitude how far a unit gain moves the pole, its phase which way (180 deg:
a positive gain moves it straight to the left, more damping; +-90 deg: only its frequency
moves, the sensor sees the mode in the wrong phase). Within ``|K_j| <= b_j`` the pole moves
left by at most ``sum_j b_j |Re r_j|`` to first order: when a damping requirement needs more
than that, no gain of the box meets it (:func:`explain_shortfalls` says so per requirement).
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import scipy.linalg

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "QUASI_STATIC_GRADIENT_M",
    "STATIC_GAINS_KEY",
    "AuthorityCut",
    "ModalAuthority",
    "QuasiStaticAuthority",
    "StaticGains",
    "SurfaceAuthority",
    "authority_notes",
    "case_authority",
    "design_verdict",
    "explain_shortfalls",
    "keep_static_gains",
    "modal_authority",
    "quasi_static_authority",
    "surface_authority",
    "two_surface_example",
]


@dataclasses.dataclass(frozen=True)
class QuasiStaticAuthority:
    """Static gains of the root bending moment and the tip twist (SI).

    Attributes
    ----------
    speed_m_s : float
    rbm_per_rad, rbm_per_gust : float
        Root bending moment per aileron deflection [N m/rad] and per gust [N m/(m/s)].
    twist_per_rad, twist_per_gust : float
        Tip twist per aileron deflection [rad/rad] and per gust [rad/(m/s)].
    """

    speed_m_s: float
    rbm_per_rad: float
    rbm_per_gust: float
    twist_per_rad: float
    twist_per_gust: float

    def aileron_per_gust(self, reduction: float) -> float:
        """Steady deflection per unit gust that cuts the root bending moment by
        ``reduction`` (0.2: 20 %) [rad/(m/s)].

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> round(auth.aileron_per_gust(0.2), 6)   # 0.2 x 800 / 40000
        0.004
        """
        return -reduction * self.rbm_per_gust / self.rbm_per_rad

    def twist_ratio(self, reduction: float) -> float:
        """Steady tip twist with that deflection / without it (1: no rise).

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> round(auth.twist_ratio(0.2), 3)   # (0.002 + 0.05 x 0.004) / 0.002
        1.1
        """
        twist = self.twist_per_gust + self.twist_per_rad * self.aileron_per_gust(reduction)
        return abs(twist) / abs(self.twist_per_gust)

    @property
    def max_reduction_without_twist_rise(self) -> float:
        """The largest root-bending-moment cut that leaves the steady twist no larger
        (0: every cut raises it).

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> auth.max_reduction_without_twist_rise   # both twist with the same sign: none
        0.0
        """
        c = self.rbm_per_gust * self.twist_per_rad / self.rbm_per_rad
        ratio = self.twist_per_gust / c if c != 0.0 else math.inf
        return min(1.0, 2.0 * ratio) if ratio > 0 else 0.0

    def to_json(self, reduction: float = 0.2) -> dict:
        """The gains and what a ``reduction`` cut costs, JSON-compatible.

        Examples
        --------
        >>> from aeroservo.design.authority import QuasiStaticAuthority
        >>> auth = QuasiStaticAuthority(80.0, rbm_per_rad=-40000.0, rbm_per_gust=800.0,
        ...                             twist_per_rad=0.05, twist_per_gust=0.002)
        >>> round(auth.to_json()["twist_ratio"], 3)
        1.1
        """
        return {
            **dataclasses.asdict(self),
            "reduction": reduction,
            "aileron_per_gust_rad_per_m_s": self.aileron_per_gust(reduction),
            "twist_ratio": self.twist_ratio(reduction),
            "max_reduction_without_twist_rise": self.max_reduction_without_twist_rise,
        }


def _steady_gain(system) -> np.ndarray:
    """``C (I - A)^{-1} B + D`` of a discrete model, (n_outputs, n_inputs)."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (system.A, system.B, system.C, system.D))
    n = A.shape[0]
    try:
        x = np.linalg.solve(np.eye(n) - A, B)
    except np.linalg.LinAlgError:
        raise CaseError(
            "quasi-static authority: I - A is singular (static divergence at this speed)"
        ) from None
    return C @ x + D


def quasi_static_authority(system, speed_m_s: float = math.nan) -> QuasiStaticAuthority:
    """The static gains of a discrete wing model (see the module notes).

    Parameters
    ----------
    system : control.StateSpace
        Discrete wing model with inputs ``aileron_deflection_rad`` and ``gust_velocity_m_s``
        and outputs ``root_bending_moment_N_m`` and ``tip_twist_rad`` (a ``LinearModel``'s
        ``system``).
    speed_m_s : float
        Its speed, recorded [m/s].

    Returns
    -------
    QuasiStaticAuthority

    Examples
    --------
    A static toy model (no states): a 1 m/s gust adds 800 N m and 0.002 rad, a radian of
    aileron takes off 40000 N m and adds 0.05 rad. A 20 % cut needs 0.004 rad per m/s
    and raises the twist by 10 %.

    >>> import control as ct
    >>> from aeroservo.design.authority import quasi_static_authority
    >>> wing = ct.ss([], [], [], [[-40000.0, 800.0], [0.05, 0.002]], 0.005,
    ...              inputs=["aileron_deflection_rad", "gust_velocity_m_s"],
    ...              outputs=["root_bending_moment_N_m", "tip_twist_rad"])
    >>> auth = quasi_static_authority(wing, 80.0)
    >>> round(auth.aileron_per_gust(0.2), 6), round(auth.twist_ratio(0.2), 3)
    (0.004, 1.1)
    """
    inputs, outputs = list(system.input_labels), list(system.output_labels)
    for name, names, what in (
        (signals.AILERON_DEFLECTION, inputs, "input"),
        (signals.GUST_VELOCITY, inputs, "input"),
        (signals.ROOT_BENDING_MOMENT, outputs, "output"),
        (signals.TIP_TWIST, outputs, "output"),
    ):
        if name not in names:
            raise CaseError(f"quasi-static authority: the model has no {what} {name!r}")
    G = _steady_gain(system)
    ia, ig = inputs.index(signals.AILERON_DEFLECTION), inputs.index(signals.GUST_VELOCITY)
    im, it = outputs.index(signals.ROOT_BENDING_MOMENT), outputs.index(signals.TIP_TWIST)
    return QuasiStaticAuthority(
        speed_m_s=float(speed_m_s),
        rbm_per_rad=float(G[im, ia]),
        rbm_per_gust=float(G[im, ig]),
        twist_per_rad=float(G[it, ia]),
        twist_per_gust=float(G[it, ig]),
    )


# --------------------------------------------------------------------------- several surfaces
#: The CS 25.341(a) gradient the surfaces' limits are judged at [m]: the longest, the slowest
#: (most nearly quasi-static) and the strongest (``U_ds = U_ref`` at 107 m).
QUASI_STATIC_GRADIENT_M = 107.0


@dataclasses.dataclass(frozen=True)
class StaticGains:
    """The steady-state gain ``G(1) = C (I - A)^{-1} B + D`` of a discrete wing model, named.

    Attributes
    ----------
    inputs, outputs : tuple of str
    gain : ndarray, shape (n_outputs, n_inputs)
        SI per SI (``root_bending_moment_N_m`` per ``flap_deflection_rad``: N m/rad).
    """

    inputs: tuple
    outputs: tuple
    gain: np.ndarray

    @classmethod
    def of(cls, system) -> StaticGains:
        """The gains of a discrete ``control.StateSpace`` (a ``LinearModel``'s ``system``).

        Examples
        --------
        >>> import control as ct
        >>> from aeroservo.design.authority import StaticGains
        >>> sys = ct.ss([[0.5]], [[1.0]], [[2.0]], [[0.0]], 0.01, inputs=["u"], outputs=["y"])
        >>> StaticGains.of(sys).value("y", "u")   # 2 / (1 - 0.5)
        4.0
        """
        return cls(tuple(system.input_labels), tuple(system.output_labels), _steady_gain(system))

    def value(self, output: str, input_: str) -> float:
        """One gain (NaN when the model lacks the output or the input).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import StaticGains
        >>> g = StaticGains(("u",), ("y",), np.array([[4.0]]))
        >>> g.value("y", "u"), g.value("CL", "u")
        (4.0, nan)
        """
        if output not in self.outputs or input_ not in self.inputs:
            return math.nan
        return float(self.gain[self.outputs.index(output), self.inputs.index(input_)])

    def to_json(self) -> dict:
        """JSON-compatible (:meth:`from_json` reads it back exactly).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import StaticGains
        >>> g = StaticGains(("u",), ("y",), np.array([[4.0]]))
        >>> StaticGains.from_json(g.to_json()).value("y", "u")
        4.0
        """
        return {
            "inputs": list(self.inputs),
            "outputs": list(self.outputs),
            "gain": np.asarray(self.gain, dtype=float).tolist(),
        }

    @classmethod
    def from_json(cls, data: dict) -> StaticGains:
        """From :meth:`to_json`'s dict (floats round-trip exactly).

        Examples
        --------
        >>> from aeroservo.design.authority import StaticGains
        >>> StaticGains.from_json({"inputs": ["u"], "outputs": ["y"], "gain": [[2.5]]}).gain
        array([[2.5]])
        """
        return cls(
            tuple(data["inputs"]), tuple(data["outputs"]), np.asarray(data["gain"], dtype=float)
        )


@dataclasses.dataclass(frozen=True)
class AuthorityCut:
    """A steady combination of the surfaces against a slow gust and what it does.

    Attributes
    ----------
    reduction : float
        The root-bending-moment cut, a fraction (0.2: 20 %; 0: none available).
    deflection_per_gust_rad_per_m_s : ndarray, shape (n_surfaces,)
        The steady deflection of each surface per m/s of gust.
    twist_ratio, lift_ratio : float
        Steady tip twist and CL with the combination / without it (1: unchanged).
    limited_by : tuple of str
        What stops a larger cut: ``"<surface> deflection"`` / ``"<surface> rate"`` at the
        design gust, ``"a full cut"`` (100 %), or ``"no surface cuts it"``.
    full_cut_gust_m_s : float
        The largest gust at which the limits allow a full (100 %) cut of this kind [m/s]:
        the bounds scale as 1 / gust, so a cut ``r`` holds up to ``full_cut_gust_m_s / r``.
    """

    reduction: float
    deflection_per_gust_rad_per_m_s: np.ndarray
    twist_ratio: float
    lift_ratio: float
    limited_by: tuple
    full_cut_gust_m_s: float = 0.0

    def gust_for_cut_m_s(self, reduction: float) -> float:
        """The largest gust at which the limits allow a steady cut ``reduction`` of this
        kind [m/s] (0: no cut at all).

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> cut = two_surface_example().twist_neutral  # r 0.1994 at 17.07 m/s
        >>> round(cut.gust_for_cut_m_s(0.1), 2)   # 0.1994 x 17.07 / 0.1
        34.03
        """
        return self.full_cut_gust_m_s / float(reduction)

    def to_json(self) -> dict:
        """JSON-compatible.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import AuthorityCut
        >>> AuthorityCut(0.3, np.array([0.01, -0.02]), 1.0, 0.9, ("flap deflection",)).to_json()[
        ...     "deflection_per_gust_rad_per_m_s"]
        [0.01, -0.02]
        """
        return {
            "reduction": self.reduction,
            "deflection_per_gust_rad_per_m_s": self.deflection_per_gust_rad_per_m_s.tolist(),
            "twist_ratio": self.twist_ratio,
            "lift_ratio": self.lift_ratio,
            "limited_by": list(self.limited_by),
            "full_cut_gust_m_s": self.full_cut_gust_m_s,
        }


def _ratio(a: float, b: float) -> float:
    """``a / b``, NaN where ``b`` is 0 or NaN (a model without the output)."""
    return float(a) / float(b) if b != 0.0 and math.isfinite(b) else math.nan


def _box_vertices(row: np.ndarray, lo: float, hi: float, bounds: np.ndarray) -> np.ndarray:
    """Every vertex of the polytope ``{d : lo <= row . d <= hi, |d_j| <= b_j}``, (k, m).

    A vertex has m active constraints: m box faces (a corner inside the slab), or m - 1 box
    faces and one slab face (the free coordinate solved from it). A linear function's
    maximum over the polytope is at one of them (exact; m is a handful of surfaces).
    """
    m = bounds.size
    scale = float(np.abs(row) @ bounds)
    tol = 1e-12 * max(scale, 1e-300)
    points = []
    for signs in itertools.product((-1.0, 1.0), repeat=m):
        corner = np.asarray(signs) * bounds
        if lo - tol <= row @ corner <= hi + tol:
            points.append(corner)
    for j in range(m):
        if row[j] == 0.0:
            continue
        others = np.array([k for k in range(m) if k != j], dtype=int)
        for signs in itertools.product((-1.0, 1.0), repeat=m - 1):
            for level in {lo, hi}:
                d = np.zeros(m)
                d[others] = np.asarray(signs) * bounds[others]
                d[j] = (level - row[others] @ d[others]) / row[j]
                if abs(d[j]) <= bounds[j] * (1.0 + 1e-12):
                    points.append(d)
    return np.array(points).reshape(-1, m)


@dataclasses.dataclass(frozen=True)
class SurfaceAuthority:
    """What the wing's surfaces together can do against a slow gust (SI; module notes).

    Attributes
    ----------
    speed_m_s : float
    surfaces : tuple of str
        The surfaces, in the model's input order.
    rbm_per_rad, twist_per_rad, cl_per_rad : ndarray, shape (n_surfaces,)
        Steady root bending moment [N m/rad], tip twist [rad/rad] and CL [1/rad] per
        deflection of each surface (the gain matrix's columns; CL NaN where not modelled).
    rbm_per_gust, twist_per_gust, cl_per_gust : float
        The same per m/s of gust.
    max_deflection_rad, max_rate_rad_s : ndarray, shape (n_surfaces,)
        Each surface's limits.
    design_gust_m_s : float
        The design gust ``U_ds`` the limits are judged at [m/s] (inf: no limits).
    gust_gradient_m : float
        Its gradient ``H`` [m]: a deflection following the 1-cos gust quasi-statically moves
        at most at ``pi V / (2 H)`` x its peak.
    """

    speed_m_s: float
    surfaces: tuple
    rbm_per_rad: np.ndarray
    twist_per_rad: np.ndarray
    cl_per_rad: np.ndarray
    rbm_per_gust: float
    twist_per_gust: float
    cl_per_gust: float
    max_deflection_rad: np.ndarray
    max_rate_rad_s: np.ndarray
    design_gust_m_s: float = math.inf
    gust_gradient_m: float = QUASI_STATIC_GRADIENT_M

    def single(self, surface: str) -> QuasiStaticAuthority:
        """One surface alone (the others held): the one-surface analysis of the module notes.

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> round(two_surface_example().single("aileron").twist_ratio(0.2), 3)
        1.5
        """
        k = self.surfaces.index(surface)
        return QuasiStaticAuthority(
            speed_m_s=self.speed_m_s,
            rbm_per_rad=float(self.rbm_per_rad[k]),
            rbm_per_gust=self.rbm_per_gust,
            twist_per_rad=float(self.twist_per_rad[k]),
            twist_per_gust=self.twist_per_gust,
        )

    @property
    def twist_null_space(self) -> np.ndarray:
        """Orthonormal basis of the combinations that leave the steady tip twist unchanged
        (the null space of the tip-twist row), (n_surfaces, n_surfaces - 1).

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> n = two_surface_example().twist_null_space[:, 0]
        >>> [round(float(abs(v)), 4) for v in n]   # twist row (0.01, 0.05): along (5, -1)
        [0.9806, 0.1961]
        """
        return scipy.linalg.null_space(self.twist_per_rad[np.newaxis, :])

    @property
    def deflection_bounds_rad_per_m_s(self) -> np.ndarray:
        """Each surface's largest steady deflection per m/s of gust within its deflection
        and rate limits at the design gust (inf: no limits).

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> b = two_surface_example().deflection_bounds_rad_per_m_s
        >>> round(float(b[0]), 5)   # 15 deg at 17.07 m/s; the rate bound is 6.6 x wider
        0.01534
        """
        u = float(self.design_gust_m_s)
        rate_per_peak = math.pi * self.speed_m_s / (2.0 * self.gust_gradient_m)
        with np.errstate(divide="ignore"):
            return np.minimum(
                self.max_deflection_rad / u, self.max_rate_rad_s / (rate_per_peak * u)
            )

    def _cut(self, lo: float, hi: float) -> AuthorityCut:
        """The largest cut over the combinations with ``lo <= twist_per_rad . d <= hi``."""
        bounds = self.deflection_bounds_rad_per_m_s
        m = bounds.size
        if not (np.all(np.isfinite(bounds)) and self.rbm_per_gust != 0.0):
            raise CaseError(
                f"quasi-static authority: design_gust_m_s = {self.design_gust_m_s!r} and "
                f"rbm_per_gust = {self.rbm_per_gust!r}; allowed: a finite gust > 0 and a "
                "gust that moves the root bending moment"
            )
        vertices = _box_vertices(self.twist_per_rad, lo, hi, bounds)
        cuts = -(vertices @ self.rbm_per_rad) / self.rbm_per_gust
        k = int(np.argmax(cuts)) if cuts.size else -1
        if k < 0 or cuts[k] <= 0.0:
            return self._combination(0.0, np.zeros(m), ("no surface cuts it",))
        d, r = vertices[k], float(cuts[k])
        full = self.design_gust_m_s * r  # the bounds scale as 1 / gust
        if r >= 1.0:  # the full cut is inside the limits: the smallest step there
            return self._combination(1.0, d / r, ("a full cut",), full)
        rate_bound = self.max_rate_rad_s / (
            math.pi * self.speed_m_s / (2.0 * self.gust_gradient_m) * self.design_gust_m_s
        )
        by_rate = rate_bound < self.max_deflection_rad / self.design_gust_m_s
        limited = tuple(
            f"{name} {'rate' if by_rate[j] else 'deflection'}"
            for j, name in enumerate(self.surfaces)
            if abs(d[j]) >= bounds[j] * (1.0 - 1e-9)
        )
        return self._combination(r, d, limited, full)

    def _combination(self, r: float, d: np.ndarray, limited: tuple, full=0.0) -> AuthorityCut:
        twist = self.twist_per_gust + self.twist_per_rad @ d
        cl = self.cl_per_gust + self.cl_per_rad @ d
        return AuthorityCut(
            reduction=r,
            deflection_per_gust_rad_per_m_s=np.asarray(d, dtype=float),
            twist_ratio=_ratio(abs(twist), abs(self.twist_per_gust)),
            lift_ratio=_ratio(cl, self.cl_per_gust),
            limited_by=limited,
            full_cut_gust_m_s=float(full),
        )

    @property
    def twist_neutral(self) -> AuthorityCut:
        """The largest steady root-bending-moment cut along the twist's null space (tip
        twist unchanged) within the limits at the design gust (one surface: none, unless
        it does not twist the tip at all).

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> cut = two_surface_example().twist_neutral
        >>> round(cut.reduction, 4), cut.limited_by, round(cut.twist_ratio, 12)
        (0.1994, ('flap deflection',), 1.0)
        """
        return self._cut(0.0, 0.0)

    @property
    def no_twist_rise(self) -> AuthorityCut:
        """The largest cut with the steady tip twist no larger in magnitude (it may fall)
        within the limits at the design gust.

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> cut = two_surface_example().no_twist_rise
        >>> round(cut.reduction, 4), round(cut.twist_ratio, 4)   # here: the same combination
        (0.1994, 1.0)
        """
        level = -2.0 * self.twist_per_gust
        return self._cut(min(0.0, level), max(0.0, level))

    def describe(self) -> str:
        """One line: the twist-neutral combination and the cut it makes within the limits.

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> print(two_surface_example().describe())  # doctest: +NORMALIZE_WHITESPACE
        quasi-static authority at 80 m/s (flap, aileron; limits at the design gust 17.07 m/s,
        H 107 m): with the tip twist unchanged the surfaces cut the steady root bending moment
        by up to 19.9 % (flap -15 deg, aileron +3 deg at the design gust; limited by flap
        deflection; CL x 0.681; a 20 % cut up to 17 m/s of gust); with the twist allowed to
        fall, 19.9 %
        """
        cut, rise = self.twist_neutral, self.no_twist_rise
        at = ", ".join(
            f"{name} {math.degrees(v * self.design_gust_m_s):+.3g} deg"
            for name, v in zip(self.surfaces, cut.deflection_per_gust_rad_per_m_s, strict=True)
        )
        return (
            f"quasi-static authority at {self.speed_m_s:g} m/s ({', '.join(self.surfaces)}; "
            f"limits at the design gust {self.design_gust_m_s:.4g} m/s, H "
            f"{self.gust_gradient_m:g} m): with the tip twist unchanged the surfaces cut the "
            f"steady root bending moment by up to {100 * cut.reduction:.3g} % ({at} at the "
            f"design gust; limited by {', '.join(cut.limited_by)}; CL x {cut.lift_ratio:.3g}; "
            f"a 20 % cut up to {cut.gust_for_cut_m_s(0.2):.3g} m/s of gust); with the twist "
            f"allowed to fall, {100 * rise.reduction:.3g} %"
        )

    def to_json(self) -> dict:
        """The gains, the null space, both cuts and each surface alone, JSON-compatible.

        Examples
        --------
        >>> from aeroservo.design.authority import two_surface_example
        >>> js = two_surface_example().to_json()
        >>> sorted(js["single"]), round(js["twist_neutral"]["reduction"], 4)
        (['aileron', 'flap'], 0.1994)
        """
        arrays = (
            "rbm_per_rad",
            "twist_per_rad",
            "cl_per_rad",
            "max_deflection_rad",
            "max_rate_rad_s",
        )
        out = {
            k: (v.tolist() if k in arrays else list(v) if k == "surfaces" else v)
            for k, v in dataclasses.asdict(self).items()
        }
        return {
            **out,
            "twist_null_space": self.twist_null_space.tolist(),
            "deflection_bounds_rad_per_m_s": self.deflection_bounds_rad_per_m_s.tolist(),
            "twist_neutral": self.twist_neutral.to_json(),
            "no_twist_rise": self.no_twist_rise.to_json(),
            "single": {name: self.single(name).to_json() for name in self.surfaces},
        }


def surface_authority(
    gains,
    speed_m_s: float,
    limits,
    *,
    design_gust_m_s: float,
    gust_gradient_m: float = QUASI_STATIC_GRADIENT_M,
) -> SurfaceAuthority:
    """The several-surface quasi-static authority of a wing model (module notes).

    Parameters
    ----------
    gains : StaticGains or control.StateSpace
        The model's steady gains (or the model): inputs ``<surface>_deflection_rad`` per
        surface and ``gust_velocity_m_s``, outputs ``root_bending_moment_N_m``,
        ``tip_twist_rad`` (and ``CL``).
    speed_m_s : float
    limits : dict
        ``{surface: (max_deflection_rad, max_rate_rad_s)}`` for every surface of the model.
    design_gust_m_s : float
        The design gust the limits are judged at [m/s] (the 107 m gradient's ``U_ds``:
        :func:`aeroservo.aero.gusts.design_gust_velocity_m_s`).
    gust_gradient_m : float
        Its gradient [m] (the rate limits: module notes).

    Returns
    -------
    SurfaceAuthority

    Examples
    --------
    A static two-surface toy: a radian of flap (trailing edge down) adds 60 000 N m and
    twists the tip -0.01 rad, one of aileron 40 000 N m and -0.05 rad; a m/s of gust adds
    4000 N m and 0.002 rad. Along the twist's null space (flap up 5 : aileron down 1) the
    moment falls by 2.6e5 N m per unit, until the flap reaches 15 deg at the 17.07 m/s
    design gust: a 20 % cut (0.2618 / 17.07 / 5 x 2.6e5 / 4000 = 0.1994).

    >>> import control as ct
    >>> from aeroservo.design.authority import surface_authority
    >>> wing = ct.ss([], [], [], [[6e4, 4e4, 4000.0], [-0.01, -0.05, 0.002]], 0.005,
    ...              inputs=["flap_deflection_rad", "aileron_deflection_rad",
    ...                      "gust_velocity_m_s"],
    ...              outputs=["root_bending_moment_N_m", "tip_twist_rad"])
    >>> limits = {"flap": (0.2618, 3.49), "aileron": (0.2618, 3.49)}
    >>> auth = surface_authority(wing, 80.0, limits, design_gust_m_s=17.07)
    >>> auth.surfaces, round(auth.twist_neutral.reduction, 4)
    (('flap', 'aileron'), 0.1994)
    """
    if not isinstance(gains, StaticGains):
        gains = StaticGains.of(gains)
    suffix = "_deflection_rad"
    surfaces = tuple(n[: -len(suffix)] for n in gains.inputs if n.endswith(suffix))
    for name, what in (
        (signals.GUST_VELOCITY, gains.inputs),
        (signals.ROOT_BENDING_MOMENT, gains.outputs),
        (signals.TIP_TWIST, gains.outputs),
    ):
        if name not in what:
            raise CaseError(f"quasi-static authority: the model has no signal {name!r}")
    missing = [s for s in surfaces if s not in limits]
    if not surfaces or missing:
        raise CaseError(
            f"quasi-static authority: surfaces {list(surfaces)}, limits for {sorted(limits)}; "
            "allowed: a model with surface inputs and limits for each"
        )

    def column(output):
        return np.array([gains.value(output, f"{s}{suffix}") for s in surfaces])

    return SurfaceAuthority(
        speed_m_s=float(speed_m_s),
        surfaces=surfaces,
        rbm_per_rad=column(signals.ROOT_BENDING_MOMENT),
        twist_per_rad=column(signals.TIP_TWIST),
        cl_per_rad=column(signals.CL),
        rbm_per_gust=gains.value(signals.ROOT_BENDING_MOMENT, signals.GUST_VELOCITY),
        twist_per_gust=gains.value(signals.TIP_TWIST, signals.GUST_VELOCITY),
        cl_per_gust=gains.value(signals.CL, signals.GUST_VELOCITY),
        max_deflection_rad=np.array([float(limits[s][0]) for s in surfaces]),
        max_rate_rad_s=np.array([float(limits[s][1]) for s in surfaces]),
        design_gust_m_s=float(design_gust_m_s),
        gust_gradient_m=float(gust_gradient_m),
    )


def two_surface_example() -> SurfaceAuthority:
    """The static two-surface toy of :func:`surface_authority`'s example (docstrings, tests).

    Examples
    --------
    >>> from aeroservo.design.authority import two_surface_example
    >>> two_surface_example().surfaces
    ('flap', 'aileron')
    """
    gains = StaticGains(
        inputs=("flap_deflection_rad", "aileron_deflection_rad", signals.GUST_VELOCITY),
        outputs=(signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST, signals.CL),
        gain=np.array([[6e4, 4e4, 4000.0], [-0.01, -0.05, 0.002], [1.2, 0.8, 0.05]]),
    )
    limits = {"flap": (0.2618, 3.49), "aileron": (0.2618, 3.49)}
    return surface_authority(gains, 80.0, limits, design_gust_m_s=17.07)


#: Key of a model's operating point under which :func:`keep_static_gains` keeps the gains of
#: every surface before a single-surface stage drops the others' columns.
STATIC_GAINS_KEY = "static_gains"


def keep_static_gains(model):
    """``model`` with its steady gains (every surface) in its operating point, returned for
    chaining before ``model.for_surface(...)`` (which copies the operating point).

    Examples
    --------
    >>> import control as ct
    >>> from types import SimpleNamespace
    >>> from aeroservo.design.authority import keep_static_gains
    >>> sys = ct.ss([[0.5]], [[1.0]], [[2.0]], [[0.0]], 0.01, inputs=["u"], outputs=["y"])
    >>> model = keep_static_gains(SimpleNamespace(system=sys, operating_point={}))
    >>> model.operating_point["static_gains"]["gain"]
    [[4.0]]
    """
    model.operating_point[STATIC_GAINS_KEY] = StaticGains.of(model.system).to_json()
    return model


def case_authority(case, models, speeds_m_s, *, design_gust_m_s: float) -> list:
    """:func:`surface_authority` of each design model of a case: the gains kept by
    :func:`keep_static_gains` (every surface, before the design picked one), else the
    model's own; the limits are the case's surfaces'.

    Parameters
    ----------
    case : WingCase
    models : list of LinearModel
    speeds_m_s : sequence of float
    design_gust_m_s : float
        The 107 m gradient's ``U_ds`` at the case's air density [m/s].

    Returns
    -------
    list of SurfaceAuthority

    Examples
    --------
    >>> import control as ct
    >>> from types import SimpleNamespace
    >>> from aeroservo.config import load_case
    >>> from aeroservo.design.authority import case_authority
    >>> wing = ct.ss([], [], [], [[6e4, 4e4, 4000.0], [-0.01, -0.05, 0.002]], 0.005,
    ...              inputs=["flap_deflection_rad", "aileron_deflection_rad",
    ...                      "gust_velocity_m_s"],
    ...              outputs=["root_bending_moment_N_m", "tip_twist_rad"])
    >>> model = SimpleNamespace(system=wing, operating_point={})
    >>> (auth,) = case_authority(load_case("luton1991-two-surface"), [model], [80.0],
    ...                          design_gust_m_s=17.07)
    >>> round(auth.twist_neutral.reduction, 4)   # the case's limits: 15 deg, 200 deg/s
    0.1994
    """
    limits = {s.name: (s.max_deflection_rad, s.max_rate_rad_s) for s in case.surfaces}
    out = []
    for model, v in zip(models, speeds_m_s, strict=True):
        kept = model.operating_point.get(STATIC_GAINS_KEY)
        gains = StaticGains.from_json(kept) if kept else StaticGains.of(model.system)
        out.append(surface_authority(gains, float(v), limits, design_gust_m_s=design_gust_m_s))
    return out


def authority_notes(authorities) -> tuple:
    """The design result's note on several surfaces: the twist-neutral cut over the design
    speeds and the slowest speed's line (:meth:`SurfaceAuthority.describe`); ``()`` for a
    wing with one surface (its analysis is :class:`QuasiStaticAuthority`'s, as before).

    Examples
    --------
    >>> from aeroservo.design.authority import authority_notes, two_surface_example
    >>> authority_notes([two_surface_example()])[0][:74]
    'quasi-static authority of flap + aileron: a twist-neutral cut of 19.9 % at'
    """
    several = [a for a in authorities if len(a.surfaces) > 1]
    if not several:
        return ()
    cuts = [100.0 * a.twist_neutral.reduction for a in several]
    speeds = [a.speed_m_s for a in several]
    head = (
        f"quasi-static authority of {' + '.join(several[0].surfaces)}: a twist-neutral cut of "
        f"{min(cuts):.3g} % at {speeds[int(np.argmin(cuts))]:g} m/s to {max(cuts):.3g} % at "
        f"{speeds[int(np.argmax(cuts))]:g} m/s of the steady root bending moment, within the "
        "limits at the design gust"
    )
    return (head, min(several, key=lambda a: a.speed_m_s).describe())


@dataclasses.dataclass(frozen=True)
class ModalAuthority:
    """First-order authority of the aileron on one open-loop mode of a design plant (SI).

    Attributes
    ----------
    speed_m_s : float
    pole_s : complex
        The open-loop pole ``ln z / dt`` [1/s].
    sensors : tuple of str
    sensitivity_1_s : ndarray, complex, shape (n_sensors,)
        ``ds / dK_j`` per sensor [1/s per (rad of aileron per sensor unit)] (module notes).
    """

    speed_m_s: float
    pole_s: complex
    sensors: tuple
    sensitivity_1_s: np.ndarray

    @property
    def phase_deg(self) -> np.ndarray:
        """Direction of each sensor's pole shift per positive gain [deg] (180: leftwards).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> ModalAuthority(80.0, -1 + 20j, ("twist_rate_rad_s",), np.array([-1.5 + 0j])).phase_deg
        array([180.])
        """
        return np.degrees(np.angle(self.sensitivity_1_s)) % 360.0

    def max_left_shift_1_s(self, gain_bounds) -> float:
        """The largest first-order leftward shift of the pole within ``|K_j| <= b_j`` [1/s].

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> auth = ModalAuthority(80.0, -1 + 20j, ("a", "b"), np.array([-1.5 + 0j, 2j]))
        >>> round(auth.max_left_shift_1_s([0.2, 0.5]), 9)   # the second only turns the pole
        0.3
        """
        bounds = np.asarray(gain_bounds, dtype=float)
        return float(np.sum(bounds * np.abs(self.sensitivity_1_s.real)))

    def needed_left_shift_1_s(self, damping_ratio: float) -> float:
        """How far left the pole must move (at its frequency) to reach ``damping_ratio``
        [1/s] (0 or less: it already has it).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> auth = ModalAuthority(80.0, 1 + 20j, ("a",), np.array([-1.5 + 0j]))
        >>> round(auth.needed_left_shift_1_s(0.05), 4)   # to Re s = -0.05 x 20 / sqrt(1 - 0.05^2)
        2.0013
        """
        w = abs(self.pole_s.imag)
        target = -damping_ratio * w / math.sqrt(1.0 - damping_ratio**2)
        return float(self.pole_s.real - target)

    def describe(self, gain_bounds=None, damping_ratio: float | None = None) -> str:
        """One line: the mode, each sensor's authority and phase, and (with bounds and a
        damping ratio) whether the gain box can reach it to first order.

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.authority import ModalAuthority
        >>> auth = ModalAuthority(80.0, 1 + 20j, ("twist_rate_rad_s",), np.array([-1.5 + 0j]))
        >>> print(auth.describe([0.5], 0.05))  # doctest: +NORMALIZE_WHITESPACE
        mode 20 rad/s (zeta -0.0499) at 80 m/s: aileron authority |ds/dK| 1.5 1/s at 180 deg
        via twist_rate_rad_s; zeta 0.05 needs 2 1/s leftwards, the gain bounds give at most
        0.75 1/s (first order: beyond the aileron's reach inside the gain bounds)
        """
        zeta = -self.pole_s.real / max(abs(self.pole_s), 1e-300)
        parts = ", ".join(
            f"{abs(r):.3g} 1/s at {ph:.0f} deg via {name}"
            for r, ph, name in zip(self.sensitivity_1_s, self.phase_deg, self.sensors, strict=True)
        )
        line = (
            f"mode {abs(self.pole_s.imag):.3g} rad/s (zeta {zeta:.3g}) at {self.speed_m_s:g} m/s: "
            f"aileron authority |ds/dK| {parts}"
        )
        if gain_bounds is not None and damping_ratio is not None:
            need = self.needed_left_shift_1_s(damping_ratio)
            have = self.max_left_shift_1_s(gain_bounds)
            verdict = (
                "within the aileron's reach: the synthesis fell short, not the surface"
                if have >= need
                else "beyond the aileron's reach inside the gain bounds"
            )
            line += (
                f"; zeta {damping_ratio:g} needs {need:.3g} 1/s leftwards, the gain bounds give "
                f"at most {have:.3g} 1/s (first order: {verdict})"
            )
        return line


def modal_authority(plant, pole_s: complex) -> ModalAuthority:
    """The aileron's first-order authority on the open-loop mode of ``plant`` nearest
    ``pole_s`` (see the module notes).

    Parameters
    ----------
    plant : DesignPlant
        A design plant (:func:`aeroservo.design.plant.design_plant`): the aileron command
        in, the sensors out.
    pole_s : complex
        Where to look [1/s]: the open-loop pole nearest it is taken.

    Returns
    -------
    ModalAuthority

    Examples
    --------
    The toy wing's torsion mode: ``theta'' + 1.2 theta' + 400 theta = -3 delta`` with
    ``delta = K theta'`` has ``Re s = -(1.2 + 3 K) / 2``, so ``ds/dK = -1.5`` 1/s per s; the
    plant's actuator and one-step delay turn it by a few degrees.

    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> from aeroservo.design.authority import modal_authority
    >>> auth = modal_authority(torsion_mode_plant(), -0.6 + 20j)
    >>> round(float(abs(auth.sensitivity_1_s[0])), 1), bool(150 < auth.phase_deg[0] < 210)
    (1.5, True)
    """
    A, Bu, _, Cy, _, _, _, _, _ = plant.matrices()
    z, W, V = scipy.linalg.eig(A, left=True, right=True)
    with np.errstate(divide="ignore", invalid="ignore"):  # delay states: z = 0, s = -inf
        s = np.log(z.astype(complex)) / plant.dt_s
    s = np.where(np.isfinite(s), s, -np.inf)
    k = int(np.argmin(np.abs(s - complex(pole_s))))
    v, w = V[:, k], W[:, k]
    dz = (w.conj() @ Bu[:, 0]) * (Cy @ v) / (w.conj() @ v)
    return ModalAuthority(
        speed_m_s=float(plant.speed_m_s),
        pole_s=complex(s[k]),
        sensors=tuple(plant.sensors),
        sensitivity_1_s=np.asarray(dz / (z[k] * plant.dt_s), dtype=complex),
    )


#: Which certificate is worst for a requirement (the smallest value, the spectral radius the
#: largest), by the row's name.
_WORST_BY = (
    ("flutter_branch", lambda c: c.flutter_branch_damping_ratio),
    ("min_damping", lambda c: c.min_damping_ratio),
    ("all design speeds stable", lambda c: -c.spectral_radius),
    ("gain_margin", lambda c: c.gain_margin_db),
    ("phase_margin", lambda c: abs(c.phase_margin_deg)),
)


def _finite(poles) -> np.ndarray:
    poles = np.asarray(poles, dtype=complex)
    return poles[np.isfinite(poles) & (np.abs(poles) > 0)]


def _worst_pole(name: str, certificates):
    """``(certificate, pole s)`` where the requirement ``name`` is worst, or None: the
    flutter branch's pole, the fastest-growing pole for stability, else the least damped
    aeroelastic pole (margins: the mode the loop crosses near is the lightly damped one)."""
    key = next((k for prefix, k in _WORST_BY if name.startswith(prefix)), None)
    if key is None:
        return None
    c = min(certificates, key=key)
    if name.startswith("all design speeds stable"):
        z = np.asarray(c.eigenvalues_z, dtype=complex)
        z = z[np.argmax(np.abs(z))]
        return c, complex(np.log(z) / c.dt_s)
    poles = _finite(c.aeroelastic_s)
    if not poles.size:
        return None
    if name.startswith("flutter_branch") and math.isfinite(c.flutter_branch_frequency_rad_s):
        k = int(np.argmin(np.abs(np.abs(poles) - c.flutter_branch_frequency_rad_s)))
        return c, complex(poles[k])
    return c, complex(poles[int(np.argmin(-poles.real / np.abs(poles)))])


def _slowest_mode(row, certificates, plants) -> str:
    """``"; <authority line>"`` of the slowest closed-loop pole at the row's
    ``worst_speed_m_s`` (a synthesis that found no feasible start), else ``""``."""
    speed = row.get("worst_speed_m_s")
    at = [k for k, c in enumerate(certificates) if speed is not None and c.speed_m_s == speed]
    if not at:
        return ""
    cert = certificates[at[0]]
    z = np.asarray(cert.eigenvalues_z, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(z[np.abs(z) > 0]) / cert.dt_s
    pole = complex(s[np.argmax(s.real)])
    auth = modal_authority(plants[at[0]], pole)
    return f"; slowest pole there {pole:.3g} 1/s, " + auth.describe()


def explain_shortfalls(requirements, certificates, plants, gain_bounds=None) -> list[str]:
    """Why each failed requirement failed, as far as the aileron can say: one line per
    failed row (``requirements`` as the design gives them), naming the requirement, the
    worst speed and the aileron's modal authority and phase on the worst mode there
    (:func:`modal_authority` on the full-order design plant of that speed).

    Parameters
    ----------
    requirements : list of dict
        ``name``, ``required``, ``measured``, ``passed`` (and optionally ``reason``).
    certificates : list of Certificate
        One per design speed, the same order as ``plants``.
    plants : list of DesignPlant
        The full-order design plants.
    gain_bounds : sequence of float, optional
        A static law's box (SI): the line then says whether it can reach the damping.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> from aeroservo.design.authority import explain_shortfalls
    >>> cert = SimpleNamespace(speed_m_s=80.0, min_damping_ratio=0.01,
    ...                        aeroelastic_s=np.array([-0.2 + 20j, -0.2 - 20j]))
    >>> row = {"name": "min_damping_ratio", "required": 0.05, "measured": 0.01, "passed": False}
    >>> explain_shortfalls([row], [cert], [torsion_mode_plant()], [0.2])[0][:60]
    'min_damping_ratio: required 0.05, measured 0.01 (worst at 80'
    """
    lines = []
    for row in requirements:
        if row["passed"]:
            continue
        measured = row["measured"]
        shown = f"{measured:.6g}" if isinstance(measured, (int, float)) else str(measured)
        head = f"{row['name']}: required {row['required']:g}, measured {shown}"
        if row.get("reason"):
            lines.append(f"{head}: {row['reason']}" + _slowest_mode(row, certificates, plants))
            continue
        worst = _worst_pole(row["name"], certificates) if certificates else None
        if worst is None:
            lines.append(head)
            continue
        cert, pole = worst
        plant = plants[[c is cert for c in certificates].index(True)]
        # the damping rows: how far the mode must move; the other rows: authority and phase
        zeta = row["required"] if "damping" in row["name"] else None
        auth = modal_authority(plant, pole)
        lines.append(
            f"{head} (worst at {cert.speed_m_s:g} m/s, closed-loop pole {pole:.3g} 1/s); "
            + auth.describe(gain_bounds, zeta)
        )
    return lines


def design_verdict(requirements, reasons=()) -> str:
    """``PASS``, or ``FAIL`` with every failed requirement and why (one line each).

    Examples
    --------
    >>> from aeroservo.design.authority import design_verdict
    >>> design_verdict([{"name": "gain_margin_db", "passed": True}])
    'PASS'
    >>> rows = [{"name": "gain_margin_db", "passed": False}]
    >>> print(design_verdict(rows, ["gain_margin_db: why"]))
    FAIL (gain_margin_db)
      gain_margin_db: why
    """
    failed = [r["name"] for r in requirements if not r["passed"]]
    if not failed:
        return "PASS"
    return "\n".join([f"FAIL ({', '.join(failed)})", *(f"  {line}" for line in reasons)])
