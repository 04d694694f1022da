r"""Assembly of the linear model from the stages' columns (see docs/linear-models.md).

:func:`step_maps` writes the bound circulation ``G_k`` and the load functional ``phi_k`` at
step k as ``C x_k + D u_k``; :func:`output_equation` forms the measured outputs;
:func:`assemble` forms the state update — the aerodynamic rows (wake shift, shed row, previous
bound, the bound two steps back under ``bdf2``, held load, q history) as sparse rows, and
the structural rows as the exact step of
``M qdd + D qd + K_t q = Q`` with the non-instantaneous load on a quadratic hold — and the
first-order-hold input shift.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg
import scipy.sparse

from aeroservo.linear.state_matrix import StateLayout

__all__ = [
    "StepMaps",
    "StateMatrices",
    "assemble",
    "output_equation",
    "quadratic_hold",
    "step_maps",
]


@dataclasses.dataclass(frozen=True)
class StepMaps:
    """``G_k = CG x_k + DG u_k`` and ``phi_k = CP x_k + DP u_k`` (dense rows)."""

    #: Bound circulations G_k from the state, shape (n_bound, n_states).
    CG: np.ndarray
    #: Bound circulations G_k from the inputs, shape (n_bound, n_inputs).
    DG: np.ndarray
    #: The load functional phi_k from the state, shape (n_phi, n_states).
    CP: np.ndarray
    #: The load functional phi_k from the inputs, shape (n_phi, n_inputs).
    DP: np.ndarray


def step_maps(layout: StateLayout, geo, near, loads, wake_dG, dt_s: float) -> StepMaps:
    """The algebraic maps of one step from the geometric, near-wake and load columns.

    The aileron rate is the backward difference ``(beta_k - beta_{k-1}) / dt``: its column
    splits between the input and the ``beta_prev`` state. Inputs: ``[beta, w]`` with an
    aileron, ``[beta_1, ..., beta_n, w]`` with n surfaces, ``[w]`` without.
    """
    n_q, n_y = layout.n_q, layout.n_y
    names = list(geo.variables)
    j_w = names.index("gust")
    n_x = layout.n_states
    n_u = 1 + layout.n_beta
    out = []
    for d_var, d_wake, d_prev, d_hist in (
        (geo.d_bound, wake_dG, None, near.d_bound),
        (geo.d_phi, loads.d_wake, (loads.d_bound_prev, loads.d_bound_prev2), near.d_phi),
    ):
        C = np.zeros((d_var.shape[0], n_x))
        D = np.zeros((d_var.shape[0], n_u))
        C[:, :n_y] = d_var[:, : 2 * n_q]
        C[:, layout.wake] = d_wake
        if d_prev is not None:
            C[:, layout.bound] = d_prev[0]
            C[:, layout.bound2] = d_prev[1]
        C[:, layout.q_hist] = d_hist
        for k in range(layout.n_beta):
            jb, jbd = _surface_columns(names, layout.n_beta, k)
            C[:, layout.beta_prev.start + k] = -d_var[:, jbd] / dt_s
            D[:, k] = d_var[:, jb] + d_var[:, jbd] / dt_s
        D[:, -1] = d_var[:, j_w]
        out.append((C, D))
    (CG, DG), (CP, DP) = out
    return StepMaps(CG=CG, DG=DG, CP=CP, DP=DP)


def _surface_columns(names: list[str], n_beta: int, k: int) -> tuple[int, int]:
    """Columns of surface k's deflection and rate among the geometric variables."""
    if n_beta == 1:
        return names.index("beta"), names.index("betadot")
    deflections = [n for n in names if n.startswith("beta_")]
    rates = [n for n in names if n.startswith("betadot_")]
    return names.index(deflections[k]), names.index(rates[k])


def quadratic_hold(A_c: np.ndarray, B: np.ndarray, dt: float, n_gauss: int = 10):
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


@dataclasses.dataclass(frozen=True)
class StateMatrices:
    """The model ``x_{k+1} = A x_k + B u_k``, ``y_k = C x_k + D u_k`` (input-shifted).

    Attributes
    ----------
    A : scipy.sparse.csr_array, shape (n_states, n_states)
    B : ndarray, shape (n_states, n_inputs)
    C : ndarray, shape (n_outputs, n_states)
    D : ndarray, shape (n_outputs, n_inputs)
    input_shift_B1 : ndarray, shape (n_y, n_inputs)
        ``x~ = x - B1 u`` on the structural states (zero elsewhere).
    """

    A: scipy.sparse.csr_array
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    input_shift_B1: np.ndarray


def _structure(system, q_s, maps: StepMaps, n_q: int):
    """Continuous structural matrices with the instantaneous aerodynamic stiffness/damping."""
    M = system.model.mass_matrix
    Minv = np.linalg.inv(M)
    K_t = system.model.tangent_stiffness(q_s)
    Dm = system.model.damping_matrix
    n_y = 2 * n_q
    A_c = np.zeros((n_y, n_y))
    A_c[:n_q, n_q:] = np.eye(n_q)
    A_c[n_q:, :n_q] = Minv @ (-K_t + maps.CP[:n_q, :n_q])
    A_c[n_q:, n_q:] = Minv @ (-Dm + maps.CP[:n_q, n_q:n_y])
    return Minv, K_t, Dm, A_c


def output_equation(system, q_s, maps: StepMaps, layout: StateLayout):
    """Outputs at step k: sensor rates and accelerations at 0.95 L, tip motion, root moment, CL.

    Accelerations from ``qdd = M^-1 (-K_t q - D qd + Q)``; the root bending moment by force
    summation (aerodynamic part of phi minus the sections' inertia), as the march.

    Returns
    -------
    Cz : ndarray, shape (8, n_states)
    Dz : ndarray, shape (8, n_inputs)
    """
    n_q = layout.n_q
    n_y = layout.n_y
    nb = system.n_bending
    Minv, K_t, Dm, _ = _structure(system, q_s, maps, n_q)
    CP, DP = maps.CP, maps.DP
    n_x, n_u = CP.shape[1], DP.shape[1]
    Cz = np.zeros((8, n_x))
    Dz = np.zeros((8, n_u))
    sen, tip = system.sensor, system.tip
    Cz[0, n_q : n_q + nb] = sen.bending[0]
    Cz[1, n_q + nb : n_y] = sen.torsion[0]
    Cqdd = Minv @ CP[:n_q]
    Cqdd[:, :n_q] += Minv @ (-K_t)
    Cqdd[:, n_q:n_y] += Minv @ (-Dm)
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
    uvlm = system.uvlm
    qdyn_area = 0.5 * uvlm.air_density_kg_m3 * system.speed_m_s**2 * uvlm.planform.area_m2
    Cz[7] = CP[n_q] / qdyn_area
    Dz[7] = DP[n_q] / qdyn_area
    return Cz, Dz


def _shift(n_rows_out: int, n_cols: int, rows, cols) -> scipy.sparse.csr_array:
    rows = np.asarray(rows)
    return scipy.sparse.csr_array(
        (np.ones(rows.size), (rows, np.asarray(cols))), shape=(n_rows_out, n_cols)
    )


def _aero_rows(layout: StateLayout, maps: StepMaps, owner: np.ndarray, CH, DH):
    """Rows of x_{k+1} other than q, qdot: sparse shift registers plus the dense rows."""
    n_x, ne, n_q = layout.n_states, layout.n_edge, layout.n_q
    n_u = maps.DG.shape[1]
    # wake rows r >= 1 copy row r - 1; history row 0 copies q, row r copies row r - 1
    n_shift = layout.n_wake - ne
    wake_shift = _shift(n_shift, n_x, np.arange(n_shift), layout.wake.start + np.arange(n_shift))
    n_h = layout.n_hist * n_q
    hist_src = np.concatenate([np.arange(n_q), layout.q_hist.start + np.arange(max(n_h - n_q, 0))])[
        :n_h
    ]
    hist = _shift(n_h, n_x, np.arange(n_h), hist_src)
    n_b2 = layout.n_bound2
    bound2_shift = _shift(n_b2, n_x, np.arange(n_b2), layout.bound.start + np.arange(n_b2))
    blocks = [
        scipy.sparse.csr_array(maps.CG[owner]),  # shed row: the edge owners' new circulation
        wake_shift,
        scipy.sparse.csr_array(maps.CG),  # G_prev of the next step
        bound2_shift,  # G_(k-2) of the next step <- G_prev (bdf2 only)
        scipy.sparse.csr_array((layout.n_beta, n_x)),  # beta_prev <- u
        scipy.sparse.csr_array(CH),  # the held load h_k
        hist,
    ]
    blocks = [b for b in blocks if b.shape[0] > 0]
    A_aero = scipy.sparse.vstack(blocks, format="csr")
    B_aero = np.zeros((n_x - layout.n_y, n_u))
    off = layout.n_y
    B_aero[:ne] = maps.DG[owner]
    B_aero[layout.bound.start - off : layout.bound.stop - off] = maps.DG
    for k in range(layout.n_beta):
        B_aero[layout.beta_prev.start - off + k, k] = 1.0
    B_aero[layout.load_prev.start - off : layout.load_prev.stop - off] = DH
    return A_aero, B_aero


def assemble(system, q_s, maps: StepMaps, Cz, Dz, layout: StateLayout) -> StateMatrices:
    """The state update and the first-order-hold input shift ``x~ = x - B1 u``.

    The generalised force is split into the part that depends on ``q_k, qdot_k`` through the
    solve at the same step (in ``A_c``) and the rest ``h_k = CH x_k + DH u_k``; the step is
    exact with h on the quadratic through ``h_{k-1}`` (the ``load_prev`` states), ``h_k`` and
    ``h_{k+1}`` (known at step k from the aerodynamic rows of ``x_{k+1}``).
    """
    n_q, n_y, n_x = layout.n_q, layout.n_y, layout.n_states
    owner = system.uvlm.separation_edges.owner
    _, _, _, A_c = _structure(system, q_s, maps, n_q)
    B_s = np.vstack([np.zeros((n_q, n_q)), np.linalg.inv(system.model.mass_matrix)])
    CH = maps.CP[:n_q].copy()
    CH[:, :n_y] = 0.0
    DH = maps.DP[:n_q]
    A_aero, B_aero = _aero_rows(layout, maps, owner, CH, DH)
    Phi_e, Gam_m1, Gam0, Gam1 = quadratic_hold(A_c, B_s, system.dt_s)
    CH_next = CH[:, n_y:]  # h_{k+1} from the aerodynamic part of x_{k+1}
    A_y = Gam0 @ CH + Gam1 @ np.asarray((A_aero.T @ CH_next.T).T)
    A_y[:, :n_y] += Phi_e
    A_y[:, layout.load_prev] += Gam_m1
    B0_y = Gam0 @ DH + Gam1 @ (CH_next @ B_aero)
    B1_y = Gam1 @ DH
    A = scipy.sparse.vstack([scipy.sparse.csr_array(A_y), A_aero], format="csr")
    B0 = np.vstack([B0_y, B_aero])
    # x~ = x - B1 u with B1 nonzero on the structural rows only
    Bt = np.asarray(A[:, :n_y] @ B1_y) + B0
    Dt = Cz[:, :n_y] @ B1_y + Dz
    assert A.shape == (n_x, n_x)
    return StateMatrices(A=A, B=Bt, C=Cz, D=Dt, input_shift_B1=B1_y)
