r"""Discrete-time linear models of the coupled wing about a static equilibrium.

One sample is one UVLM step ``dt`` (the march's step). The model is linearised about the
static aeroelastic equilibrium ``q_s`` at a speed and angle of attack (or trimmed to a lift)
with the wake **geometry frozen** at its developed equilibrium shape: the wing is held at
``q_s`` and the free wake convected until the truncated wake is full (as the march's
``start="static"``), then the wake points are frozen.

States (deviations from the operating point)
    ``q`` (n_q, generalised coordinates [m, rad]) and ``qdot``; the wake ring circulations
    ``wake_r{r}_e{e}`` (n_rows x n_edge, youngest row first [m^2/s]); the bound ring
    circulations of the previous step ``bound_j{j}_i{i}`` (for dG/dt [m^2/s]); the aileron
    deflection of the previous step ``beta_prev_rad``.
Inputs
    ``aileron_deflection_rad`` (trailing edge down), ``gust_velocity_m_s`` (uniform
    vertical gust); names from :mod:`aeroservo.signals`. The
    aileron rate is the backward difference ``(beta_k - beta_{k-1}) / dt``, exactly as the
    march forms it with an ideal actuator.
Outputs
    ``bending_velocity_m_s``, ``twist_rate_rad_s``, ``bending_acceleration_m_s2``,
    ``twist_acceleration_rad_s2`` (at 0.95 L, the march's sensor channels),
    ``tip_bending_m``, ``tip_twist_rad``, ``root_bending_moment_N_m``, ``CL``.

Construction (see docs/linear-models.md)
    At a step the bound circulation ``G`` solves the no-penetration system
    ``A(q) G = -(V + w + V_wake(q) Gamma_w - V_surf(q, qdot, beta, betadot)) . n(q)``, and
    the loads follow from ``G``, ``G_prev`` and ``Gamma_w``. With frozen wake geometry the
    circulation columns are formed exactly: ``dG/dGamma_w = -A^{-1} N_w`` from the normal
    influence matrix of the wake rings; the loads' direct dependence on the wake (the
    velocity it induces on the bound filaments) by an adjoint: one influence evaluation per
    output. The structural, aileron and gust columns are central differences of the full
    UVLM solve (the geometric nonlinearity: normals and positions move with q).
    The wake update ``Gamma_w <- [G(owner); shift(Gamma_w)]`` is exact.

    The structure over one step is the exact solution of
    ``M qddot + D qdot + K_t q = Q(t)`` with the aerodynamic load split into its
    instantaneous part (linear in ``q, qdot`` through the solve at the same step, as in every
    Hamming evaluation) and the part from the step's aerodynamic state and inputs, which the
    march's multistep formulas interpolate between whole steps: here it is held by a
    first-order hold between steps k and k+1 (the aerodynamic state at k+1 is known at k;
    the input at k+1 is removed by the usual FOH state shift ``x~ = x - B1 u``, so the
    ``q``/``qdot`` states equal the coordinates only where the inputs are zero).
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
from pathlib import Path

import control as ct
import numpy as np
import scipy.linalg
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

from aeroservo import signals
from aeroservo.aero.biot_savart import normal_influence
from aeroservo.errors import CaseError

__all__ = [
    "FD_TIP_STEP",
    "INPUT_NAMES",
    "NEAR_WAKE_CHORDS",
    "OUTPUT_NAMES",
    "LinearModel",
    "linearize",
]

INPUT_NAMES = (signals.AILERON_DEFLECTION, signals.GUST_VELOCITY)
OUTPUT_NAMES = (
    "bending_velocity_m_s",
    "twist_rate_rad_s",
    "bending_acceleration_m_s2",
    "twist_acceleration_rad_s2",
    "tip_bending_m",
    "tip_twist_rad",
    "root_bending_moment_N_m",
    "CL",
)

#: Central-difference step of the geometric (structural and aileron) columns, as a tip
#: motion: 1e-4 of the semi-span in bending, 1e-4 rad in twist and aileron. The lattice is
#: smooth in the geometry: truncation ~ step^2 relative (1e-8) and round-off ~ eps/step
#: (1e-12 relative); tests check two step sizes agree (docs/linear-models.md).
FD_TIP_STEP = 1.0e-4
#: Steps of the columns in which the solve is exactly quadratic (rates, gust): the central
#: difference is exact for any step; these only keep round-off small [m/s, rad/s].
_RATE_STEP = 1.0e-3
#: Youngest wake rows whose positions follow the trailing edge's displacement at the step
#: they were shed (the rest of the wake geometry is frozen). With the whole geometry frozen
#: the shed rows stay where the equilibrium put them while the edge moves, which misses a
#: load proportional to the steady circulation times the edge displacement; measured against
#: the march (docs/linear-models.md): the rows of the first two root chords of wake remove
#: most of it (coarse mesh, 90 m/s: normalised RMS error 3 % -> 1 %).
NEAR_WAKE_CHORDS = 2.0


@contextlib.contextmanager
def _blas_single_thread():
    """Run OpenBLAS single-threaded inside the block (restored afterwards).

    The eigen-solver and the assembly make thousands of small BLAS calls; on a loaded
    2-core machine OpenBLAS's spinning worker threads made them 100-200x slower (measured:
    84 s instead of 0.4 s for the modes at 100 m/s). threadpoolctl is not a dependency, so
    the OpenBLAS copies loaded by numpy and scipy are found in /proc/self/maps and set through
    their C API; anything unexpected makes this a no-op.
    """
    saved = []
    try:
        import ctypes

        paths = set()
        with open("/proc/self/maps") as maps:
            for line in maps:
                part = line.split()
                if len(part) >= 6 and "openblas" in part[-1] and ".so" in part[-1]:
                    paths.add(part[-1])
        for path in sorted(paths):
            lib = ctypes.CDLL(path)
            for suffix in ("64_", "_64_", "", "_"):
                get = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
                put = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    break
            else:
                get = getattr(lib, "openblas_get_num_threads", None)
                put = getattr(lib, "openblas_set_num_threads", None)
            if get is None or put is None:
                continue
            n = int(get())
            put(1)
            saved.append((put, n))
    except Exception:  # noqa: BLE001 - best effort; never fail the computation for this
        pass
    try:
        yield
    finally:
        for put, n in saved:
            try:
                put(n)
            except Exception:  # noqa: BLE001
                pass


class _UniformGust:
    """A uniform vertical gust whose velocity the linearisation sets [m/s]."""

    def __init__(self):
        self.w_m_s = 0.0

    def vertical_velocity_m_s(self, x_m, t_s):
        return np.full(np.shape(x_m), self.w_m_s, dtype=float)


@dataclasses.dataclass(frozen=True)
class _Layout:
    n_q: int
    n_rows: int
    n_edge: int
    n_bound: int
    n_hist: int = 0

    @property
    def n_y(self) -> int:
        return 2 * self.n_q

    @property
    def n_wake(self) -> int:
        return self.n_rows * self.n_edge

    @property
    def wake(self) -> slice:
        return slice(self.n_y, self.n_y + self.n_wake)

    @property
    def bound(self) -> slice:
        s = self.n_y + self.n_wake
        return slice(s, s + self.n_bound)

    @property
    def beta_prev(self) -> int:
        return self.n_y + self.n_wake + self.n_bound

    @property
    def load_prev(self) -> slice:
        return slice(self.beta_prev + 1, self.beta_prev + 1 + self.n_q)

    @property
    def q_hist(self) -> slice:
        s = self.load_prev.stop
        return slice(s, s + self.n_hist * self.n_q)

    @property
    def n_states(self) -> int:
        return self.load_prev.stop + self.n_hist * self.n_q


class LinearModel:
    """A discrete-time linear model of the coupled wing (see the module notes).

    Attributes
    ----------
    system : control.StateSpace
        ``x_{k+1} = A x_k + B u_k``, ``y_k = C x_k + D u_k``, ``dt = dt_s``, named signals.
    dt_s : float
        Sample time (one UVLM step) [s].
    operating_point : dict
        ``speed_m_s``, ``alpha_rad``, ``q_static`` (list), ``CL``, ``lift_N``,
        ``tip_bending_m``, ``tip_twist_rad``, ``n_q``, ``labels``, ``n_wake_rows``,
        ``n_edge``, ``n_bound``, ``natural_frequencies_rad_s``, ``case_toml``.
    """

    def __init__(self, system: ct.StateSpace, operating_point: dict):
        self.system = system
        self.dt_s = float(system.dt)
        self.operating_point = dict(operating_point)
        self._reference = None
        op = self.operating_point
        self._layout = _Layout(
            int(op["n_q"]),
            int(op["n_wake_rows"]),
            int(op["n_edge"]),
            int(op["n_bound"]),
            int(op.get("near_wake_rows", 0)),
        )

    @property
    def n_states(self) -> int:
        return self.system.nstates

    @property
    def n_q(self) -> int:
        return self._layout.n_q

    def structural_slice(self) -> slice:
        """States ``q`` and ``qdot``."""
        return slice(0, self._layout.n_y)

    # ------------------------------------------------------------------ modes
    def _structural_scaling(self) -> np.ndarray:
        """State weights making structural and circulation parts comparable."""
        op = self.operating_point
        lay = self._layout
        w = np.ones(self.n_states)
        tip = np.abs(np.asarray(op["tip_shapes"], dtype=float))
        chord = float(op["root_chord_m"])
        # q in tip chords / tip radians; circulation in "equivalent incidence" G/(pi V c)
        w[: lay.n_q] = np.maximum(tip, 1e-3) / np.where(
            np.arange(lay.n_q) < op["n_bending"], chord, 1.0
        )
        w[lay.n_y :] = 1.0 / (math.pi * float(op["speed_m_s"]) * chord)
        w[lay.beta_prev] = 1.0
        # copies of other states (previous load, q history) do not count
        w[lay.load_prev] = 0.0
        w[lay.q_hist] = 0.0
        return w

    def eigen(self, n_modes: int | None = None):
        """The aeroelastic eigenvalues ``z`` and eigenvectors of the (structural) branches.

        The n_q modes of largest structural participation are found by shift-invert Arnoldi
        iterations about the in-vacuo frequencies (the full spectrum also holds ~n_wake fast
        wake poles of no interest here).

        Returns
        -------
        z : ndarray, shape (n_modes,), complex
            Discrete eigenvalues (upper half-plane or real), sorted by frequency.
        vectors : ndarray, shape (n_states, n_modes), complex
            Unit eigenvectors (true, unscaled states).
        participation : ndarray, shape (n_modes,)
            Structural share of the scaled eigenvector [0, 1].
        """
        with _blas_single_thread():
            return _structural_modes(self, n_modes)

    def aeroelastic_modes(self, n_modes: int | None = None) -> list[dict]:
        """Dominant aeroelastic modes, sorted by frequency.

        Returns
        -------
        list of dict
            ``frequency_rad_s`` (|s|), ``damping_ratio`` (-Re s/|s|), ``eigenvalue_z``
            (complex), ``eigenvalue_s`` (complex, ``ln z / dt`` [1/s]),
            ``growth_rate_1_s``, ``participation``.
        """
        z, _, part = self.eigen(n_modes)
        out = []
        for zi, pi in zip(z, part, strict=True):
            s = np.log(complex(zi)) / self.dt_s
            mag = abs(s)
            out.append(
                {
                    "frequency_rad_s": float(mag),
                    "damping_ratio": float(-s.real / mag) if mag > 0 else 1.0,
                    "eigenvalue_z": complex(zi),
                    "eigenvalue_s": complex(s),
                    "growth_rate_1_s": float(s.real),
                    "participation": float(pi),
                }
            )
        return out

    # ------------------------------------------------------------------ I/O
    def save(self, path) -> Path:
        """Write the model (``.npz``) with the operating point and case in its metadata."""
        from aeroservo.lti.statespace_io import save_statespace

        return save_statespace(path, self.system, {"linear_model": self.operating_point})

    @classmethod
    def load(cls, path) -> LinearModel:
        """Read a model written by :meth:`save`."""
        from aeroservo.lti.statespace_io import load_statespace

        loaded = load_statespace(path)
        op = loaded.metadata.get("linear_model")
        if op is None:
            raise CaseError(f"path = {str(path)!r}: not a model written by LinearModel.save")
        return cls(loaded.system, op)


# ---------------------------------------------------------------------- eigen
def _structural_modes(model: LinearModel, n_modes: int | None):
    lay = model._layout
    A = np.asarray(model.system.A)
    dt = model.dt_s
    n_q = lay.n_q
    n_modes = n_q if n_modes is None else int(n_modes)
    omegas = np.asarray(model.operating_point["natural_frequencies_rad_s"], dtype=float)
    w = model._structural_scaling()
    solver = _ShiftInvert(A, lay)
    cand_z: list[complex] = []
    cand_v: list[np.ndarray] = []
    for omega in omegas:
        sigma = complex(np.exp(1j * omega * dt))
        op = solver.operator(sigma)
        vals, vecs = scipy.sparse.linalg.eigs(op, k=6, which="LM", tol=1e-12, ncv=24, maxiter=5000)
        for nu, v in zip(vals, vecs.T, strict=True):
            cand_z.append(sigma + 1.0 / nu)
            cand_v.append(v)
    # deduplicate (same eigenvalue found from two shifts), keep upper half-plane + real
    z_arr = np.array(cand_z)
    v_arr = np.array(cand_v).T
    keep: list[int] = []
    for i, z in enumerate(z_arr):
        if z.imag < -1e-12:
            continue
        if any(abs(z - z_arr[j]) < 1e-9 * max(1.0, abs(z)) for j in keep):
            continue
        keep.append(i)
    z_arr, v_arr = z_arr[keep], v_arr[:, keep]
    scaled = v_arr * w[:, None]
    ys = np.linalg.norm(scaled[: lay.n_y], axis=0)
    part = ys**2 / np.maximum(np.linalg.norm(scaled, axis=0) ** 2, 1e-300)
    # one branch per structural coordinate: Hungarian on the q-part participation
    qpart = np.abs(scaled[:n_q]) / np.maximum(np.linalg.norm(scaled[:n_q], axis=0), 1e-300)
    cost = -(qpart * part[None, :])
    rows, cols = scipy.optimize.linear_sum_assignment(cost)
    chosen = cols[np.argsort(rows)]
    z_sel = z_arr[chosen]
    v_sel = v_arr[:, chosen]
    p_sel = part[chosen]
    s = np.log(z_sel.astype(complex)) / dt
    order = np.argsort(np.abs(s))[:n_modes]
    vecs = v_sel[:, order]
    vecs = vecs / np.linalg.norm(vecs, axis=0)
    return z_sel[order], vecs, p_sel[order]


class _ShiftInvert:
    """Solves (A - sigma I) x = b using the wake's shift structure.

    The wake rows r >= 1 only copy row r - 1 each step, so their block of A - sigma I is
    block lower-bidiagonal and is eliminated by a forward recurrence; what remains is a
    dense Schur complement on the ~100 other states (y, wake row 0, G_prev, beta_prev).
    """

    def __init__(self, A: np.ndarray, lay: _Layout):
        n = A.shape[0]
        ne = lay.n_edge
        q_idx = np.arange(lay.wake.start + ne, lay.wake.stop)
        p_idx = np.setdiff1d(np.arange(n), q_idx)
        self.n, self.ne, self.p_idx, self.q_idx = n, ne, p_idx, q_idx
        self.n_q_rows = lay.n_rows - 1
        self.App = A[np.ix_(p_idx, p_idx)].astype(complex)
        self.Apq = A[np.ix_(p_idx, q_idx)].astype(complex)
        # row 1 of the wake copies row 0 (a p-state)
        self.row0_in_p = np.searchsorted(p_idx, np.arange(lay.wake.start, lay.wake.start + ne))

    def _solve_N(self, b: np.ndarray, sigma: complex) -> np.ndarray:
        """x with -sigma x_r + x_{r-1} = b_r (x_0 = 0), b shape (n_q_rows*ne, m)."""
        R, ne = self.n_q_rows, self.ne
        b = b.reshape(R, ne, -1)
        x = np.empty_like(b)
        prev = np.zeros_like(b[0])
        for r in range(R):
            prev = (prev - b[r]) / sigma
            x[r] = prev
        return x.reshape(R * ne, -1)

    def operator(self, sigma: complex):
        ne, R = self.ne, self.n_q_rows
        # N^-1 A_qp: A_qp is the identity from wake row 0 into wake row 1
        aqp = np.zeros((R * ne, ne), dtype=complex)
        aqp[:ne] = np.eye(ne)
        ninv_aqp = self._solve_N(aqp, sigma)
        schur = self.App - sigma * np.eye(self.App.shape[0])
        schur[:, self.row0_in_p] -= self.Apq @ ninv_aqp
        lu = scipy.linalg.lu_factor(schur)
        p_idx, q_idx = self.p_idx, self.q_idx

        def solve(b):
            b = np.asarray(b, dtype=complex).ravel()
            bp, bq = b[p_idx], b[q_idx]
            ninv_bq = self._solve_N(bq[:, None], sigma)[:, 0]
            xp = scipy.linalg.lu_solve(lu, bp - self.Apq @ ninv_bq)
            rhs = bq.copy()
            rhs[:ne] -= xp[self.row0_in_p]
            xq = self._solve_N(rhs[:, None], sigma)[:, 0]
            x = np.empty(self.n, dtype=complex)
            x[p_idx], x[q_idx] = xp, xq
            return x

        return scipy.sparse.linalg.LinearOperator((self.n, self.n), matvec=solve, dtype=complex)


# ---------------------------------------------------------------------- building blocks
def _phi(system, q, loads) -> np.ndarray:
    """Load functionals: generalised force (n_q), lift [N], aerodynamic root moment [N m]."""
    width = system.strip_width_m
    y = system.strip_y_m
    Q = system.model.generalised_aero_force(q, y, width, loads.force_z_N_per_m, loads.moment_ea_N)
    lift = float(np.sum(loads.lift_N_per_m * width))
    rbm = float(np.sum(y * width * loads.force_z_N_per_m))
    return np.concatenate([Q, [lift, rbm]])


def _wake_incidence(uvlm, n_rows: int, n_edge: int, points: np.ndarray):
    """Segments of the frozen wake grid and their circulation per unit ring circulation."""
    from aeroservo.aero.uvlm import wake_segments

    n_w = n_rows * n_edge
    base = wake_segments(
        points, np.zeros((n_rows, n_edge)), True, uvlm.freestream_direction, uvlm.far_length_m
    )
    inc = np.zeros((base.n_segments, n_w))
    for j in range(n_w):
        c = np.zeros(n_w)
        c[j] = 1.0
        soup = wake_segments(
            points,
            c.reshape(n_rows, n_edge),
            True,
            uvlm.freestream_direction,
            uvlm.far_length_m,
        )
        inc[:, j] = soup.circulation
    return base, inc


def _filaments(uvlm, geom, g):
    """Bound filament circulations, vectors and mid-points (as the filament load model)."""
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    r = geom.ring_vertices_m
    gs = np.concatenate([g[:, :1], np.diff(g, axis=1)], axis=1)
    s_a, s_b = r[:-1, :-1], r[1:, :-1]
    gc = np.zeros((ns + 1, nc))
    gc[1:-1] = g[:-1] - g[1:]
    tip_free = uvlm.options.tip_shedding
    gc[-1] = 0.0 if tip_free else g[-1]
    gc[0] = 0.0 if (pf.symmetric or tip_free) else -g[0]
    c_a, c_b = r[:, :-1], r[:, 1:]
    mids = np.concatenate([0.5 * (s_a + s_b).reshape(-1, 3), 0.5 * (c_a + c_b).reshape(-1, 3)])
    lvec = np.concatenate([(s_b - s_a).reshape(-1, 3), (c_b - c_a).reshape(-1, 3)])
    gam = np.concatenate([gs.ravel(), gc.ravel()])
    return mids, lvec, gam, (s_a, s_b, c_a, c_b)


def _force_weights(system, uvlm, geom, q) -> np.ndarray:
    """d(phi)/d(filament force), shape (n_phi, n_filaments, 3), by probing the integration.

    The load integration is linear in the filament forces at fixed geometry, so unit forces
    give its matrix exactly.
    """
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    _, _, _, (s_a, s_b, c_a, c_b) = _filaments(uvlm, geom, np.zeros((ns, nc)))
    s_mid, c_mid = 0.5 * (s_a + s_b), 0.5 * (c_a + c_b)
    zero_span = np.zeros((ns, nc, 3))
    zero_chord = np.zeros((ns + 1, nc, 3))
    dp = np.zeros((ns, nc))
    n_f = ns * nc + (ns + 1) * nc

    def phi_of(f_span, f_chord):
        forces = f_span + 0.5 * (f_chord[:-1] + f_chord[1:])
        loads = uvlm.integrate_loads(geom, forces, dp, (s_mid, f_span, c_mid, f_chord, zero_span))
        return _phi(system, q, loads)

    phi0 = phi_of(zero_span, zero_chord)
    out = np.zeros((phi0.size, n_f, 3))
    k = 0
    for arr_shape, is_span in (((ns, nc), True), ((ns + 1, nc), False)):
        for idx in np.ndindex(*arr_shape):
            for comp in range(3):
                fs, fc = zero_span.copy(), zero_chord.copy()
                (fs if is_span else fc)[idx + (comp,)] = 1.0
                out[:, k, comp] = phi_of(fs, fc) - phi0
            k += 1
    return out


# ---------------------------------------------------------------------- linearize
def _developed_wake(system, q):
    """Hold the wing at q until the truncated wake is full (as march._initial_state)."""
    uvlm = system.uvlm
    kin = system.kinematics(q, np.zeros_like(q))
    wake = uvlm.initial_state()
    n_hold = int(uvlm.max_wake_rows)
    for k in range(n_hold):
        sol = uvlm.solve(wake, kin, -(n_hold - k) * system.dt_s)
        wake = uvlm.advance(wake, sol)
    return wake


def _quadratic_hold(A_c: np.ndarray, B: np.ndarray, dt: float, n_gauss: int = 10):
    """Exact step of ``x' = A_c x + B h(t)`` with h the quadratic through h_{k-1}, h_k, h_{k+1}.

    Returns ``(Phi, G_m1, G_0, G_1)`` with
    ``x_{k+1} = Phi x_k + G_m1 h_{k-1} + G_0 h_k + G_1 h_{k+1}``. The moments
    ``J_m = int_0^dt e^{A (dt - tau)} B (tau/dt)^m dtau`` are Gauss-Legendre quadratures of a
    smooth integrand (``|A dt| < 1.5``: 10 points are exact to round-off).
    """
    nodes, weights = np.polynomial.legendre.leggauss(n_gauss)
    s = 0.5 * (nodes + 1.0)
    w = 0.5 * weights * dt
    J = [np.zeros_like(B) for _ in range(3)]
    for sk, wk in zip(s, w, strict=True):
        e = scipy.linalg.expm(A_c * (dt * (1.0 - sk))) @ B
        for m in range(3):
            J[m] += wk * sk**m * e
    Phi = scipy.linalg.expm(A_c * dt)
    # Lagrange basis on s = -1, 0, 1
    return Phi, 0.5 * (J[2] - J[1]), J[0] - J[2], 0.5 * (J[2] + J[1])


def _check_speed(speed_m_s):
    if (
        isinstance(speed_m_s, bool)
        or not isinstance(speed_m_s, (int, float, np.number))
        or not (math.isfinite(speed_m_s) and speed_m_s > 0)
    ):
        raise CaseError(f"speed_m_s = {speed_m_s!r}: must be a finite number > 0 [m/s]")


def linearize(
    case,
    *,
    speed_m_s: float,
    alpha_rad: float | None = None,
    trim_lift_N: float | None = None,
    curvature: str | None = None,
    fd_tip_step: float = FD_TIP_STEP,
    near_wake_rows: int | None = None,
    static_solution=None,
) -> LinearModel:
    """Linear discrete-time model about the static equilibrium (see the module notes).

    Parameters
    ----------
    case : WingCase or str
        Case (or preset name / TOML path).
    speed_m_s : float
        Freestream speed [m/s].
    alpha_rad : float, optional
        Root angle of attack [rad]; the starting guess of the trim when ``trim_lift_N`` is
        given (default 2 deg).
    trim_lift_N : float, optional
        Trim alpha so that the static equilibrium carries this lift of the modelled wing [N].
    curvature : {"linear", "nonlinear"}, optional
        Overrides the case's structural curvature model.
    fd_tip_step : float
        Central-difference step of the geometric columns as a tip motion (fraction of the
        semi-span in bending, rad in twist and aileron) [-].
    near_wake_rows : int, optional
        Number of the youngest wake rows whose position follows the trailing-edge motion at
        their shedding (first order, prescribed convection); 0 freezes the whole wake
        geometry. Default: the rows of :data:`NEAR_WAKE_CHORDS` root chords.
    static_solution : StaticSolution, optional
        Reuse an equilibrium already solved at this speed and angle (skips the static solve).

    Returns
    -------
    LinearModel
    """
    from aeroservo.config import case_to_toml, load_case
    from aeroservo.coupled.static import solve_static, trim_alpha
    from aeroservo.coupled.system import AeroelasticSystem

    if isinstance(case, (str, Path)):
        case = load_case(str(case))
    _check_speed(speed_m_s)
    if not (isinstance(fd_tip_step, float) and 0 < fd_tip_step < 0.1):
        raise CaseError(f"fd_tip_step = {fd_tip_step!r}: must be a float in (0, 0.1)")
    gust = _UniformGust()

    def make(alpha):
        return AeroelasticSystem(
            case,
            speed_m_s=float(speed_m_s),
            alpha_rad=float(alpha),
            gust=gust,
            curvature=curvature,
        )

    if trim_lift_N is not None:
        if not (isinstance(trim_lift_N, (int, float)) and math.isfinite(trim_lift_N)):
            raise CaseError(f"trim_lift_N = {trim_lift_N!r}: must be a finite number [N]")
        a0 = math.radians(2.0) if alpha_rad is None else float(alpha_rad)
        alpha_rad, static = trim_alpha(make, float(trim_lift_N), alpha0_rad=a0)
        system = make(alpha_rad)
    else:
        if alpha_rad is None:
            raise CaseError("alpha_rad is required unless trim_lift_N is given [rad]")
        if not (isinstance(alpha_rad, (int, float)) and math.isfinite(alpha_rad)):
            raise CaseError(f"alpha_rad = {alpha_rad!r}: must be a finite number [rad]")
        system = make(alpha_rad)
        static = static_solution if static_solution is not None else solve_static(system)
    if system.uvlm.options.load_model != "filament":
        raise CaseError(
            f"load_model = {system.uvlm.options.load_model!r}: linearize supports 'filament'"
        )
    if near_wake_rows is None:
        travel = system.speed_m_s * system.dt_s
        near_wake_rows = int(
            math.ceil(NEAR_WAKE_CHORDS * system.planform.root_chord_m / travel - 1e-9)
        )
    if not (isinstance(near_wake_rows, int) and 0 <= near_wake_rows <= 32):
        raise CaseError(f"near_wake_rows = {near_wake_rows!r}: must be an integer in 0..32")
    q_s = np.asarray(static.q, dtype=float)
    with _blas_single_thread():
        return _assemble(
            system, q_s, static, gust, fd_tip_step, near_wake_rows, case_to_toml(system.case)
        )


def _assemble(system, q_s, static, gust, fd_tip_step, n_hist, case_toml) -> LinearModel:
    import scipy.linalg as sla

    from aeroservo.coupled.static import coordinate_fd_steps

    uvlm = system.uvlm
    pf = uvlm.planform
    ns, nc = pf.n_span, pf.n_chord
    n_b = ns * nc
    n_q = system.n_q
    dt = system.dt_s
    rho = uvlm.air_density_kg_m3
    owner = uvlm.separation_edges.owner
    n_e = owner.size

    # the developed wake is full but not yet truncated; from the next step on the march's
    # wake ends in a straight tail (no closing starting vortex): linearise that regime
    wake = dataclasses.replace(_developed_wake(system, q_s), tail=True)
    n_rows = wake.n_rows
    n_hist = min(n_hist, n_rows)
    lay = _Layout(n_q, n_rows, n_e, n_b, n_hist)
    n_w = lay.n_wake
    zeros_q = np.zeros(n_q)
    kin0 = system.kinematics(q_s, zeros_q)
    core = uvlm.core_options()

    # --- reference geometry, influence of the frozen wake on the bound lattice
    sol_free = uvlm.solve(
        dataclasses.replace(
            wake, circulation=np.zeros_like(wake.circulation), bound_circulation=np.zeros((ns, nc))
        ),
        kin0,
        0.0,
    )
    geom = sol_free.geometry
    wake_pts = sol_free.wake_points_m  # row 0 = the separation edge of the reference shape
    wake_soup0, inc_w = _wake_incidence(uvlm, n_rows, n_e, wake_pts)
    cps = geom.control_points_m.reshape(-1, 3)
    nrm = geom.normals.reshape(-1, 3)
    lu = uvlm.influence_lu(geom, "unsteady")
    n_w_normal = normal_influence(cps, nrm, wake_soup0, **core) @ inc_w  # (n_b, n_w)
    G_w = -sla.lu_solve(lu, n_w_normal, check_finite=False)  # dG/dGamma_w

    # wake update: row 0 <- G[owner], rows shift, the oldest falls off
    E = np.zeros((n_w, n_b))
    E[np.arange(n_e), owner] = 1.0
    S = np.zeros((n_w, n_w))
    S[np.arange(n_e, n_w), np.arange(n_w - n_e)] = 1.0

    # --- reference circulation: the fixed point of the frozen-wake map at q_s
    all_rows = np.tile(np.eye(n_e), (n_rows, 1))[:, :] @ E[:n_e]  # G -> every row
    g_free = sol_free.bound_circulation.ravel()
    g_ref = np.linalg.solve(np.eye(n_b) - G_w @ all_rows, g_free)
    circ_ref = (all_rows @ g_ref).reshape(n_rows, n_e)
    wake_ref = dataclasses.replace(
        wake, circulation=circ_ref, bound_circulation=g_ref.reshape(ns, nc)
    )
    sol_ref = uvlm.solve(wake_ref, kin0, 0.0)

    # --- structural / input columns: central differences of the full solve
    def evaluate(q, qdot, beta, betadot, w):
        gust.w_m_s = w
        try:
            kin = system.kinematics(q, qdot, beta, betadot)
            sol = uvlm.solve(wake_ref, kin, 0.0)
        finally:
            gust.w_m_s = 0.0
        return sol.bound_circulation.ravel(), _phi(system, q, sol.loads)

    steps = coordinate_fd_steps(system, fd_tip_step)
    V = system.speed_m_s
    span = system.case.geometry.semispan_m
    n_phi = n_q + 2
    cols_G = []
    cols_P = []
    # variables: q (n_q), qdot (n_q), beta, betadot, w
    # rates: a tip speed of 1e-4 V in bending, a twist rate of 1e-4 V/c (exact: quadratic)
    nb = system.n_bending
    rate_scale = np.where(np.arange(n_q) < nb, V / span, V / pf.root_chord_m)
    var_steps = list(steps) + list(steps * rate_scale)
    var_steps += [fd_tip_step, _RATE_STEP * V / pf.root_chord_m, _RATE_STEP * V]
    n_var = len(var_steps)
    for j in range(n_var):
        h = var_steps[j]
        args_p = [q_s.copy(), zeros_q.copy(), 0.0, 0.0, 0.0]
        args_m = [q_s.copy(), zeros_q.copy(), 0.0, 0.0, 0.0]
        if j < n_q:
            args_p[0][j] += h
            args_m[0][j] -= h
        elif j < 2 * n_q:
            args_p[1][j - n_q] += h
            args_m[1][j - n_q] -= h
        else:
            args_p[2 + j - 2 * n_q] = h
            args_m[2 + j - 2 * n_q] = -h
        gp, pp = evaluate(*args_p)
        gm, pm = evaluate(*args_m)
        cols_G.append((gp - gm) / (2 * h))
        cols_P.append((pp - pm) / (2 * h))
    dG = np.array(cols_G).T  # (n_b, n_var)
    dP = np.array(cols_P).T  # (n_phi, n_var)

    # near-wake rows displaced with the edge at their shedding step: d/d q_{k-r}
    hist_G = np.zeros((n_b, n_hist * n_q))
    hist_P = np.zeros((n_phi, n_hist * n_q))
    if n_hist:
        from aeroservo.aero.lattice import build_bound_geometry

        def edge_of(q):
            return uvlm.separation_edge_points(
                build_bound_geometry(pf, system.kinematics(q, zeros_q))
            )

        for j in range(n_q):
            h = steps[j]
            dq = np.zeros(n_q)
            dq[j] = h
            d_edge = (edge_of(q_s + dq) - edge_of(q_s - dq)) / (2 * h)
            for r in range(n_hist):
                res = []
                for sign in (1.0, -1.0):
                    pts = np.array(wake_ref.points_m)
                    pts[r] += sign * h * d_edge
                    wk = dataclasses.replace(wake_ref, points_m=pts)
                    sol = uvlm.solve(wk, kin0, 0.0)
                    res.append((sol.bound_circulation.ravel(), _phi(system, q_s, sol.loads)))
                col = r * n_q + j
                hist_G[:, col] = (res[0][0] - res[1][0]) / (2 * h)
                hist_P[:, col] = (res[0][1] - res[1][1]) / (2 * h)

    # --- circulation columns of the loads at fixed geometry
    g0 = sol_ref.bound_circulation
    gprev0 = wake_ref.bound_circulation
    from aeroservo.aero.uvlm import wake_segments

    soup_ref = wake_segments(wake_pts, circ_ref, True, uvlm.freestream_direction, uvlm.far_length_m)

    def loads_phi(g, gprev):
        loads = uvlm.loads(geom, g, gprev, soup_ref, circ_ref, 0.0, steady=False)
        return _phi(system, q_s, loads)

    scale_g = max(float(np.abs(g0).max()), V * pf.panel_chord_m * 1e-2)
    hg = 1e-4 * scale_g
    P_G = np.zeros((n_phi, n_b))
    P_p = np.zeros((n_phi, n_b))
    base = loads_phi(g0, gprev0)
    for j in range(n_b):
        d = np.zeros(n_b)
        d[j] = hg
        d = d.reshape(ns, nc)
        # exactly quadratic in g: the central difference is exact
        P_G[:, j] = (loads_phi(g0 + d, gprev0) - loads_phi(g0 - d, gprev0)) / (2 * hg)
        # exactly affine in g_prev
        P_p[:, j] = (loads_phi(g0, gprev0 + d) - base) / hg

    # direct dependence on the wake: velocity induced at the bound filaments (adjoint)
    W = _force_weights(system, uvlm, geom, q_s)  # (n_phi, n_f, 3)
    mids, lvec, gam, _ = _filaments(uvlm, geom, g0)
    P_w_direct = np.zeros((n_phi, n_w))
    for i in range(n_phi):
        m = rho * gam[:, None] * np.cross(lvec, W[i])
        infl = normal_influence(mids, m, wake_soup0, **core)  # (n_f, n_seg)
        P_w_direct[i] = infl.sum(axis=0) @ inc_w
    P_w = P_G @ G_w + P_w_direct

    # --- assemble the step-k algebraic maps in x = [y, Gamma_w, G_prev, beta_prev], u
    n_x = lay.n_states
    n_y = lay.n_y
    CG = np.zeros((n_b, n_x))
    DG = np.zeros((n_b, 2))
    CP = np.zeros((n_phi, n_x))
    DP = np.zeros((n_phi, 2))
    iq, iqd = slice(0, n_q), slice(n_q, n_y)
    jb, jbd, jw = 2 * n_q, 2 * n_q + 1, 2 * n_q + 2
    for C_, D_, d_, wcol, pcol, hcol in (
        (CG, DG, dG, G_w, None, hist_G),
        (CP, DP, dP, P_w, P_p, hist_P),
    ):
        C_[:, :n_y] = d_[:, : 2 * n_q]
        C_[:, lay.q_hist] = hcol
        C_[:, lay.wake] = wcol
        if pcol is not None:
            C_[:, lay.bound] = pcol
        # betadot = (beta - beta_prev)/dt
        C_[:, lay.beta_prev] = -d_[:, jbd] / dt
        D_[:, 0] = d_[:, jb] + d_[:, jbd] / dt
        D_[:, 1] = d_[:, jw]

    # aerodynamic state update (rows of x_{k+1} other than y)
    A_aero = np.zeros((n_x - n_y, n_x))
    B_aero = np.zeros((n_x - n_y, 2))
    off = n_y
    A_aero[lay.wake.start - off : lay.wake.stop - off] = E @ CG
    A_aero[lay.wake.start - off : lay.wake.stop - off, lay.wake] += S
    B_aero[lay.wake.start - off : lay.wake.stop - off] = E @ DG
    A_aero[lay.bound.start - off : lay.bound.stop - off] = CG
    B_aero[lay.bound.start - off : lay.bound.stop - off] = DG
    B_aero[lay.beta_prev - off, 0] = 1.0

    # structure: M qdd + D qd + K_t q = Q; Q = (instantaneous in y) + h (the rest)
    M = system.model.mass_matrix
    Minv = np.linalg.inv(M)
    K_t = system.model.tangent_stiffness(q_s)
    Dm = system.model.damping_matrix
    A_c = np.zeros((n_y, n_y))
    A_c[iq, iqd] = np.eye(n_q)
    A_c[iqd, iq] = Minv @ (-K_t + CP[:n_q, iq])
    A_c[iqd, iqd] = Minv @ (-Dm + CP[:n_q, iqd])
    B_s = np.vstack([np.zeros((n_q, n_q)), Minv])
    CH = CP[:n_q].copy()
    CH[:, :n_y] = 0.0
    DH = DP[:n_q]
    # previous step's load part h_{k-1} (for the quadratic hold)
    lp = slice(lay.load_prev.start - off, lay.load_prev.stop - off)
    A_aero[lp] = CH
    B_aero[lp] = DH
    # history of q for the near-wake positions: q_{k-1} <- q_k, q_{k-r-1} <- q_{k-r}
    qh0 = lay.q_hist.start - off
    for r in range(n_hist):
        rows = slice(qh0 + r * n_q, qh0 + (r + 1) * n_q)
        if r == 0:
            A_aero[rows, iq] = np.eye(n_q)
        else:
            A_aero[rows, lay.q_hist.start + (r - 1) * n_q : lay.q_hist.start + r * n_q] = np.eye(
                n_q
            )
    Phi_e, Gam_m1, Gam0, Gam1 = _quadratic_hold(A_c, B_s, dt)

    A = np.zeros((n_x, n_x))
    B0 = np.zeros((n_x, 2))
    B1 = np.zeros((n_x, 2))
    A[n_y:] = A_aero
    B0[n_y:] = B_aero
    CH_next = CH[:, n_y:]  # h_{k+1} from the aerodynamic part of x_{k+1}
    A[:n_y, :n_y] = Phi_e
    A[:n_y, lay.load_prev] += Gam_m1
    A[:n_y] += Gam0 @ CH + Gam1 @ (CH_next @ A_aero)
    B0[:n_y] = Gam0 @ DH + Gam1 @ (CH_next @ B_aero)
    B1[:n_y] = Gam1 @ DH

    # outputs at step k
    n_out = len(OUTPUT_NAMES)
    Cz = np.zeros((n_out, n_x))
    Dz = np.zeros((n_out, 2))
    sen, tip = system.sensor, system.tip
    nb = system.n_bending
    Cz[0, n_q : n_q + nb] = sen.bending[0]
    Cz[1, n_q + nb : n_y] = sen.torsion[0]
    # accelerations qdd = M^-1 (-K_t q - D qd + Q)
    Cqdd = Minv @ CP[:n_q]
    Cqdd[:, iq] += Minv @ (-K_t)
    Cqdd[:, iqd] += Minv @ (-Dm)
    Dqdd = Minv @ DP[:n_q]
    Cz[2] = sen.bending[0] @ Cqdd[:nb]
    Dz[2] = sen.bending[0] @ Dqdd[:nb]
    Cz[3] = sen.torsion[0] @ Cqdd[nb:]
    Dz[3] = sen.torsion[0] @ Dqdd[nb:]
    Cz[4, :nb] = tip.bending[0]
    Cz[5, nb:n_q] = tip.torsion[0]
    rb, rt = system.root_moment_inertia_rows()
    Cz[6] = CP[n_q + 1] - (rb @ Cqdd[:nb] + rt @ Cqdd[nb:])
    Dz[6] = DP[n_q + 1] - (rb @ Dqdd[:nb] + rt @ Dqdd[nb:])
    qdyn_area = 0.5 * rho * V**2 * pf.area_m2
    Cz[7] = CP[n_q] / qdyn_area
    Dz[7] = DP[n_q] / qdyn_area

    # first-order-hold input shift: x~ = x - B1 u
    Bt = A @ B1 + B0
    Dt = Cz @ B1 + Dz

    labels = list(system.model.labels)
    states = [f"q_{lab}" for lab in labels] + [f"qdot_{lab}" for lab in labels]
    states += [f"wake_r{r}_e{e}" for r in range(n_rows) for e in range(n_e)]
    states += [f"bound_j{j}_i{i}" for j in range(ns) for i in range(nc)]
    states += ["beta_prev_rad"] + [f"load_prev_{lab}" for lab in labels]
    states += [f"q_hist{r + 1}_{lab}" for r in range(n_hist) for lab in labels]
    sys_ = ct.ss(
        A,
        Bt,
        Cz,
        Dt,
        dt,
        inputs=list(INPUT_NAMES),
        outputs=list(OUTPUT_NAMES),
        states=states,
        name=f"aeroservo_linear_{V:g}m_s".replace(".", "p"),
    )
    op = {
        "speed_m_s": float(V),
        "alpha_rad": float(system.alpha_rad),
        "q_static": [float(v) for v in q_s],
        "CL": float(static.CL),
        "lift_N": float(static.lift_N),
        "tip_bending_m": float(static.tip_bending_m),
        "tip_twist_rad": float(static.tip_twist_rad),
        "CL_unsteady_reference": float(sol_ref.CL),
        "n_q": n_q,
        "n_bending": int(nb),
        "labels": labels,
        "n_wake_rows": int(n_rows),
        "n_edge": int(n_e),
        "n_bound": int(n_b),
        "near_wake_rows": int(n_hist),
        "dt_s": float(dt),
        "root_chord_m": float(pf.root_chord_m),
        "tip_shapes": [float(v) for v in np.concatenate([tip.bending[0], tip.torsion[0]])],
        "natural_frequencies_rad_s": [float(v) for v in system.model.natural_frequencies_rad_s],
        "fd_tip_step": float(fd_tip_step),
        "input_shift_B1": B1[:n_y].tolist(),
        "case_toml": case_toml,
    }
    model = LinearModel(sys_, op)
    # the linearisation point (not saved): for checks against direct UVLM solves
    model._reference = {
        "system": system,
        "wake": wake_ref,
        "kinematics": kin0,
        "solution": sol_ref,
        "gust": gust,
        "P_w_direct": P_w_direct,
        "P_G": P_G,
        "G_w": G_w,
        "P_p": P_p,
    }
    return model
