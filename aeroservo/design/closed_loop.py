r"""The discrete closed loop of a design plant and a (static or dynamic) controller.

The march's timing (docs/development/briefs-2026-12-15.md): at step k the controller's output
is ``u_k = C_d xc_k + D_d y_k`` (no state change), the sensors ``y_k = C_y x_k + D_yu u_k +
D_yw w_k`` (acceleration sensors already delayed by the plant), and once the step is
accepted ``xc_{k+1} = A_d xc_k + B_d y_k``. Positive feedback: ``u = +K y``. The algebraic
loop through ``D_yu`` is solved with ``E = (1 - D_d D_yu)^{-1}`` (one control input; with
several, one per surface, ``E = (I - D_d D_yu)^{-1}``). With
``X = [x; xc]``:

.. math::

    u = E (D_d C_y x + C_d xc + D_d D_yw w), \qquad
    y = C_y x + D_yu u + D_yw w,

    X_{k+1} = A_{cl} X_k + B_{cl} w_k, \quad z_k = C_{cl} X_k + D_{cl} w_k.

The same function builds the loop from NumPy arrays (certificates, grid searches) and from
CasADi expressions (the synthesis), so the optimised and the certified loop are one formula.

A continuous controller ``(A_c, B_c, C_c, D_c)`` is mapped to a model's step by the
bilinear (Tustin) map without prewarping (:func:`aeroservo.controllers.base.tustin`, the
march's own, given :func:`matrix_ops` for CasADi), ``a = dt/2``:
``A_d = (I - aA_c)^{-1}(I + aA_c)``, ``B_d = (I - aA_c)^{-1} B_c dt``,
``C_d = C_c (I - aA_c)^{-1}``, ``D_d = D_c + a C_c (I - aA_c)^{-1} B_c``
(= ``control.sample_system(sys, dt, "tustin")``).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

__all__ = ["closed_loop_matrices", "matrix_ops"]


def _np_ops():
    return np.vstack, np.hstack, np.eye, np.linalg.solve


def _ca_ops():
    def vcat(blocks):
        return ca.vertcat(*blocks)

    def hcat(blocks):
        return ca.horzcat(*blocks)

    return vcat, hcat, ca.DM.eye, ca.solve


def matrix_ops(*mats):
    """``(vcat, hcat, eye, solve)`` of the matrices' kind: CasADi if any is, else NumPy.

    ``(eye, solve)`` is the ``linalg`` of :func:`aeroservo.controllers.base.tustin`, so the
    synthesis maps a symbolic controller with the march's formula.

    Examples
    --------
    >>> import numpy as np
    >>> vcat, hcat, eye, solve = matrix_ops(np.ones((1, 1)))
    >>> solve(2.0 * eye(2), np.ones(2)).tolist()
    [0.5, 0.5]
    """
    if any(type(m).__module__.startswith("casadi") for m in mats):
        return _ca_ops()
    return _np_ops()


def closed_loop_matrices(plant_matrices, Ad, Bd, Cd, Dd):
    """``A_cl, B_cl, C_cl, D_cl`` of the loop (see the module notes).

    Parameters
    ----------
    plant_matrices : tuple
        ``A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw`` (:meth:`DesignPlant.matrices`).
    Ad, Bd, Cd, Dd : arrays or casadi expressions
        Discrete controller, shapes (N, N), (N, n_y), (n_u, N), (n_u, n_y); N may be 0
        (static gain ``Dd``); ``n_u`` the plant's control inputs.

    Returns
    -------
    A_cl : (n + N, n + N)
    B_cl : (n + N, n_w)
    C_cl : (n_z, n + N)
    D_cl : (n_z, n_w)

    Examples
    --------
    A scalar plant ``x+ = 0.9 x + u + w``, ``y = z = x``, under the static gain
    ``u = -0.5 y``: the loop's pole is ``0.9 - 0.5``.

    >>> import numpy as np
    >>> from aeroservo.design.closed_loop import closed_loop_matrices
    >>> one, zero = np.ones((1, 1)), np.zeros((1, 1))
    >>> plant = (0.9 * one, one, one, one, zero, zero, one, zero, zero)
    >>> A_cl, B_cl, C_cl, D_cl = closed_loop_matrices(plant, np.zeros((0, 0)),
    ...     np.zeros((0, 1)), np.zeros((1, 0)), -0.5 * one)
    >>> float(A_cl[0, 0])
    0.4
    """
    vcat, hcat, eye, solve = matrix_ops(Ad, Bd, Cd, Dd)
    if vcat is not np.vstack:
        plant_matrices = [
            M if type(M).__module__.startswith("casadi") else ca.DM(np.asarray(M, dtype=float))
            for M in plant_matrices
        ]
    A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw = plant_matrices
    N = Ad.shape[0]
    if Dd.shape[0] == 1:
        E = 1.0 / (1.0 - Dd @ Dyu)  # (1, 1)
        Kx = E * (Dd @ Cy)  # u = Kx x + Kc xc + Kw w
        Kw = E * (Dd @ Dyw)
    else:  # several surfaces: (I - D_d D_yu) u = ...
        loop = eye(Dd.shape[0]) - Dd @ Dyu
        Kx, Kw = solve(loop, Dd @ Cy), solve(loop, Dd @ Dyw)
    top_A = A + Bu @ Kx
    B_top = Bw + Bu @ Kw
    C_top = Cz + Dzu @ Kx
    D_cl = Dzw + Dzu @ Kw
    if N == 0:
        return top_A, B_top, C_top, D_cl
    Kc = E * Cd if Dd.shape[0] == 1 else solve(loop, Cd)
    Cy_u = Cy + Dyu @ Kx  # y in terms of x (through u)
    A_cl = vcat([hcat([top_A, Bu @ Kc]), hcat([Bd @ Cy_u, Ad + Bd @ (Dyu @ Kc)])])
    B_cl = vcat([B_top, Bd @ (Dyw + Dyu @ Kw)])
    C_cl = hcat([C_top, Dzu @ Kc])
    return A_cl, B_cl, C_cl, D_cl
