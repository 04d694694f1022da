"""Beam finite elements: Euler-Bernoulli bending (Hermite cubic) + St-Venant torsion (linear).

The independent reference for coupled bending-torsion modes and static responses. Each node
carries ``(v, v', phi)``: deflection (+z) [m], slope [-] and twist (nose-up) [rad]; the root
node is clamped. Element matrices use the actual spanwise-varying section properties,
integrated by Gauss quadrature inside each element, and a consistent mass matrix with the
inertial coupling of a CG offset ``x_cg`` aft of the elastic axis:

    T = 1/2 int [m vdot^2 - 2 m x_cg vdot phidot + I_alpha phidot^2] dy,
    U = 1/2 int [EI v''^2 + GJ phi'^2] dy.

Hermite cubics converge in the bending eigenvalues as ``h^4`` and linear torsion elements as
``h^2`` (consistent mass); tests check both rates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from aeroservo.config import WingCase
from aeroservo.config.checks import integer_in_range
from aeroservo.errors import CaseError

__all__ = ["BeamMesh", "FEModes", "FEStatic", "assemble_beam", "fem_modes", "fem_static"]

# Gauss points per element: mass integrands are degree 6 in the element coordinate times the
# (piecewise-)linear section properties, and 4 points integrate degree 7 exactly.
_ELEMENT_GAUSS = 4
_DOF_PER_NODE = 3
#: Most beam elements, the bound of ``structure.n_elements`` in the case schema.
_MAX_ELEMENTS = 2000

Load = float | Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True, eq=False)
class BeamMesh:
    """Assembled, root-clamped beam matrices.

    Attributes
    ----------
    node_y_m : ndarray, shape (n_elements + 1,)
        Node stations, root first [m].
    mass_matrix, stiffness_matrix : ndarray, shape (3 n_elements, 3 n_elements)
        Free degrees of freedom ``(v, v', phi)`` of nodes 1..n_elements, node-major [SI].
    """

    node_y_m: np.ndarray
    mass_matrix: np.ndarray
    stiffness_matrix: np.ndarray

    def nodal(self, vector: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Split free-dof vectors ``(n_dof, ...)`` into nodal v, v', phi, each ``(n_nodes, ...)``.

        The clamped root node (zeros) is included as the first row.
        """
        vector = np.asarray(vector, dtype=float)
        full = np.concatenate([np.zeros((_DOF_PER_NODE,) + vector.shape[1:]), vector], axis=0)
        return full[0::3], full[1::3], full[2::3]


@dataclass(frozen=True, eq=False)
class FEModes:
    """Coupled natural modes from beam finite elements.

    Attributes
    ----------
    frequencies_rad_s : ndarray, shape (n_modes,)
        Natural frequencies, ascending [rad/s].
    node_y_m : ndarray, shape (n_nodes,)
        Node stations [m].
    deflection, slope, twist : ndarray, shape (n_nodes, n_modes)
        Mass-normalised mode shapes: v [m], v' [-], phi [rad] per unit modal coordinate.
    bending_fraction : ndarray, shape (n_modes,)
        Share of each mode's stiffness energy stored in bending (1: pure bending, 0: torsion).
    mesh : BeamMesh
        The assembled matrices.
    """

    frequencies_rad_s: np.ndarray
    node_y_m: np.ndarray
    deflection: np.ndarray
    slope: np.ndarray
    twist: np.ndarray
    bending_fraction: np.ndarray
    mesh: BeamMesh


@dataclass(frozen=True, eq=False)
class FEStatic:
    """Static response of the beam finite-element model.

    Attributes
    ----------
    node_y_m : ndarray, shape (n_nodes,)
        Node stations [m].
    deflection_m, slope, twist_rad : ndarray, shape (n_nodes,)
        Nodal deflection (+z) [m], slope [-] and twist (nose-up) [rad].
    """

    node_y_m: np.ndarray
    deflection_m: np.ndarray
    slope: np.ndarray
    twist_rad: np.ndarray


def _element_quadrature(
    node_y_m: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Gauss points ``s`` in [0, 1], weights, element lengths and physical stations (n_el, n_g)."""
    t, w = np.polynomial.legendre.leggauss(_ELEMENT_GAUSS)
    s = 0.5 * (t + 1.0)
    weight = 0.5 * w
    length = np.diff(node_y_m)
    y = node_y_m[:-1, None] + length[:, None] * s[None, :]
    return s, weight, length, y


def _hermite(s: np.ndarray, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hermite cubic shape functions and second y-derivatives, (n_el, n_g, 4)."""
    h = length[:, None, None]
    s = s[None, :, None]
    ones = np.ones_like(h)
    n = np.concatenate(
        [
            ones * (1 - 3 * s**2 + 2 * s**3),
            h * (s - 2 * s**2 + s**3),
            ones * (3 * s**2 - 2 * s**3),
            h * (-(s**2) + s**3),
        ],
        axis=-1,
    )
    n_ss = np.concatenate(
        [ones * (-6 + 12 * s), h * (-4 + 6 * s), ones * (6 - 12 * s), h * (-2 + 6 * s)], axis=-1
    )
    return n, n_ss / h**2


def _linear(s: np.ndarray, length: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Linear shape functions and y-derivatives, (n_el, n_g, 2)."""
    h = length[:, None, None]
    s = s[None, :, None]
    ones = np.ones_like(h)
    n = np.concatenate([ones * (1 - s), ones * s], axis=-1)
    n_s = np.concatenate([-ones / h, ones / h], axis=-1)
    return n, n_s


def _element_dofs(n_elements: int) -> np.ndarray:
    """Global dof numbers of each element's (v0, v0', v1, v1', phi0, phi1), shape (n_el, 6)."""
    first = _DOF_PER_NODE * np.arange(n_elements)[:, None]
    return first + np.array([0, 1, 3, 4, 2, 5])[None, :]


def _scatter(element_matrices: np.ndarray, dofs: np.ndarray, n_dof: int) -> np.ndarray:
    matrix = np.zeros((n_dof, n_dof))
    rows = np.broadcast_to(dofs[:, :, None], element_matrices.shape)
    cols = np.broadcast_to(dofs[:, None, :], element_matrices.shape)
    np.add.at(matrix, (rows.ravel(), cols.ravel()), element_matrices.ravel())
    return matrix


def assemble_beam(case: WingCase, n_elements: int | None = None) -> BeamMesh:
    """Assemble the clamped-root bending-torsion beam of a case on a uniform mesh.

    Parameters
    ----------
    case : WingCase
        Validated case (semi-span and section properties).
    n_elements : int, optional
        Number of elements; default ``case.structure.n_elements``.

    Returns
    -------
    BeamMesh
        Mass and stiffness matrices of the free degrees of freedom.
    """
    n_el = case.structure.n_elements if n_elements is None else n_elements
    n_el = integer_in_range(n_el, "n_elements", 1, _MAX_ELEMENTS)
    nodes = np.linspace(0.0, case.geometry.semispan_m, n_el + 1)
    s, weight, length, y = _element_quadrature(nodes)
    xi = y / case.geometry.semispan_m
    mass = case.sections.evaluate("mass_per_length_kg_m", xi)
    inertia = case.sections.evaluate("inertia_per_length_kg_m", xi)
    offset = case.sections.evaluate("cg_offset_m", xi)
    ei = case.sections.evaluate("bending_stiffness_N_m2", xi)
    gj = case.sections.evaluate("torsion_stiffness_N_m2", xi)

    nw, nw_yy = _hermite(s, length)
    nt, nt_y = _linear(s, length)
    dy = weight[None, :] * length[:, None]  # physical weights (n_el, n_g) [m]

    m_ww = np.einsum("eg,egi,egj->eij", dy * mass, nw, nw)
    m_wt = -np.einsum("eg,egi,egj->eij", dy * mass * offset, nw, nt)
    m_tt = np.einsum("eg,egi,egj->eij", dy * inertia, nt, nt)
    k_ww = np.einsum("eg,egi,egj->eij", dy * ei, nw_yy, nw_yy)
    k_tt = np.einsum("eg,egi,egj->eij", dy * gj, nt_y, nt_y)

    me = np.zeros((n_el, 6, 6))
    me[:, :4, :4], me[:, :4, 4:], me[:, 4:, :4], me[:, 4:, 4:] = (
        m_ww,
        m_wt,
        np.swapaxes(m_wt, 1, 2),
        m_tt,
    )
    ke = np.zeros((n_el, 6, 6))
    ke[:, :4, :4], ke[:, 4:, 4:] = k_ww, k_tt

    dofs = _element_dofs(n_el)
    n_dof = _DOF_PER_NODE * (n_el + 1)
    free = slice(_DOF_PER_NODE, n_dof)  # clamp the root node (v = v' = phi = 0)
    mass_matrix = _scatter(me, dofs, n_dof)[free, free]
    stiffness_matrix = _scatter(ke, dofs, n_dof)[free, free]
    return BeamMesh(node_y_m=nodes, mass_matrix=mass_matrix, stiffness_matrix=stiffness_matrix)


def fem_modes(case: WingCase, n_modes: int | None = None, n_elements: int | None = None) -> FEModes:
    """Coupled bending-torsion natural modes of the beam finite-element model.

    Parameters
    ----------
    case : WingCase
        Validated case.
    n_modes : int, optional
        Number of lowest modes; default ``n_bending_modes + n_torsion_modes`` of the case.
    n_elements : int, optional
        Mesh size; default ``case.structure.n_elements``.

    Returns
    -------
    FEModes
        Frequencies [rad/s] and mass-normalised nodal shapes.
    """
    mesh = assemble_beam(case, n_elements)
    n_dof = mesh.mass_matrix.shape[0]
    wanted = (
        case.structure.n_bending_modes + case.structure.n_torsion_modes
        if n_modes is None
        else n_modes
    )
    if (
        isinstance(wanted, bool)
        or not isinstance(wanted, int | np.integer)
        or not 1 <= wanted <= n_dof
    ):
        raise CaseError(
            f"n_modes = {wanted!r}: expected an integer from 1 to {n_dof} (3 per element)"
        )
    # Solve M x = mu K x for the largest mu = 1 / omega^2: the lowest frequencies then come
    # with relative accuracy (the direct K x = omega^2 M x loses ~eps * cond(K) ~ 1e-6 on the
    # lowest mode at 160 elements; this form stays near 1e-8).
    inverse_eigenvalues, vectors = scipy.linalg.eigh(
        mesh.mass_matrix, mesh.stiffness_matrix, subset_by_index=[n_dof - int(wanted), n_dof - 1]
    )
    eigenvalues = 1.0 / inverse_eigenvalues[::-1]
    vectors = vectors[:, ::-1]
    vectors = vectors / np.sqrt(np.einsum("im,ij,jm->m", vectors, mesh.mass_matrix, vectors))
    v, slope, twist = mesh.nodal(vectors)
    bending_only = vectors.copy()
    bending_only[2::3] = 0.0
    bending_energy = np.einsum("im,ij,jm->m", bending_only, mesh.stiffness_matrix, bending_only)
    total_energy = np.einsum("im,ij,jm->m", vectors, mesh.stiffness_matrix, vectors)
    return FEModes(
        frequencies_rad_s=np.sqrt(np.clip(eigenvalues, 0.0, None)),
        node_y_m=mesh.node_y_m,
        deflection=v,
        slope=slope,
        twist=twist,
        bending_fraction=bending_energy / total_energy,
        mesh=mesh,
    )


def _distributed(load: Load, name: str, y: np.ndarray) -> np.ndarray:
    values = load(y) if callable(load) else np.full(y.shape, load, dtype=float)
    values = np.broadcast_to(np.asarray(values, dtype=float), y.shape)
    if not np.all(np.isfinite(values)):
        raise CaseError(f"{name}: load values must be finite numbers (got NaN or inf)")
    return values


def fem_static(
    case: WingCase,
    force_z_N_per_m: Load = 0.0,
    moment_ea_N: Load = 0.0,
    n_elements: int | None = None,
) -> FEStatic:
    """Static response of the beam to distributed loads (consistent load vector).

    The loads are integrated against the element shape functions (Hermite in bending, linear
    in twist) and the clamped-root stiffness system is solved.

    Parameters
    ----------
    case : WingCase
        Validated case: the beam's sections and, by default, its mesh.
    force_z_N_per_m : float or callable
        Distributed force along +z, a number or a function of ``y_m`` (vectorised) [N/m].
    moment_ea_N : float or callable
        Distributed moment about the elastic axis, nose-up positive, number or function [N m/m].
    n_elements : int, optional
        Mesh size; default ``case.structure.n_elements``.

    Returns
    -------
    FEStatic
        Nodal deflection, slope and twist.
    """
    mesh = assemble_beam(case, n_elements)
    n_el = len(mesh.node_y_m) - 1
    s, weight, length, y = _element_quadrature(mesh.node_y_m)
    nw, _ = _hermite(s, length)
    nt, _ = _linear(s, length)
    dy = weight[None, :] * length[:, None]
    force = _distributed(force_z_N_per_m, "force_z_N_per_m", y)
    moment = _distributed(moment_ea_N, "moment_ea_N", y)
    fe = np.concatenate(
        [np.einsum("eg,egi->ei", dy * force, nw), np.einsum("eg,egi->ei", dy * moment, nt)], axis=1
    )
    n_dof = _DOF_PER_NODE * (n_el + 1)
    load = np.zeros(n_dof)
    np.add.at(load, _element_dofs(n_el).ravel(), fe.ravel())
    solution = scipy.linalg.solve(mesh.stiffness_matrix, load[_DOF_PER_NODE:], assume_a="pos")
    v, slope, twist = mesh.nodal(solution)
    return FEStatic(node_y_m=mesh.node_y_m, deflection_m=v, slope=slope, twist_rad=twist)
