"""``aeroservo modes``: natural frequencies of the wing structure."""

from __future__ import annotations

import numpy as np

from aeroservo.cli import options as opt
from aeroservo.cli.common import emit_or_show

__all__ = ["modal_summary", "modes", "print_modes_table"]


def _bending_share(stiffness: np.ndarray, vectors: np.ndarray, n_bending: int) -> np.ndarray:
    """Share of each mode's strain energy in bending, (n_modes,) [-]."""
    bending = vectors[:n_bending]
    part = np.einsum("im,ij,jm->m", bending, stiffness[:n_bending, :n_bending], bending)
    return part / np.einsum("im,ij,jm->m", vectors, stiffness, vectors)


def modal_summary(case) -> dict:
    """Frequencies of a case: closed-form/uncoupled, Rayleigh-Ritz coupled and finite-element.

    Returns a plain dict (frequencies in rad/s) with the keys of ``aeroservo modes --json``.
    FE modes are matched to Rayleigh-Ritz modes by type (bending- or torsion-dominated) and
    order, because the lowest FE modes may include a torsion mode above the modal basis.
    """
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.structure import build_modal_model
    from aeroservo.structure.fem import fem_modes

    model = build_modal_model(case)
    share = _bending_share(model.stiffness_matrix, model.mode_vectors, model.n_bending)
    kinds = ["bending" if s >= 0.5 else "torsion" for s in share]
    fem = fem_modes(case, n_modes=min(2 * model.n_q, 3 * case.structure.n_elements))
    fem_kinds = ["bending" if s >= 0.5 else "torsion" for s in fem.bending_fraction]
    matched = []
    for kind in kinds:
        rank = sum(1 for k in kinds[: len(matched)] if k == kind)
        candidates = [w for w, k in zip(fem.frequencies_rad_s, fem_kinds, strict=True) if k == kind]
        matched.append(float(candidates[rank]) if rank < len(candidates) else float("nan"))
    return {
        "case": case.name,
        "bending_rad_s": model.bending_frequencies_rad_s.tolist(),
        "torsion_rad_s": model.torsion_frequencies_rad_s.tolist(),
        "coupled_rad_s": model.natural_frequencies_rad_s.tolist(),
        "coupled_mode_types": kinds,
        "fem_coupled_rad_s": fem.frequencies_rad_s[: model.n_q].tolist(),
        "fem_matched_rad_s": matched,
        "fem_n_elements": case.structure.n_elements,
    }


def print_modes_table(summary: dict) -> None:
    """Print the modal summary of :func:`modal_summary` as a rich table (the ``modes`` command)."""
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Natural frequencies of {summary['case']} (rad/s)")
    table.add_column("mode", justify="right")
    table.add_column("type")
    table.add_column("Rayleigh-Ritz (rad/s)", justify="right")
    table.add_column("(Hz)", justify="right")
    table.add_column(f"beam FE, {summary['fem_n_elements']} el. (rad/s)", justify="right")
    table.add_column("RR/FE - 1 (%)", justify="right")
    for index, (omega, kind, fem) in enumerate(
        zip(
            summary["coupled_rad_s"],
            summary["coupled_mode_types"],
            summary["fem_matched_rad_s"],
            strict=True,
        )
    ):
        diff = f"{100.0 * (omega / fem - 1.0):+.3f}" if np.isfinite(fem) else "-"
        table.add_row(
            str(index + 1), kind, f"{omega:.3f}", f"{omega / (2 * np.pi):.3f}", f"{fem:.3f}", diff
        )
    console = Console()
    console.print(table)
    console.print(
        "uncoupled bending (rad/s): " + ", ".join(f"{w:.2f}" for w in summary["bending_rad_s"])
    )
    console.print(
        "uncoupled torsion (rad/s): " + ", ".join(f"{w:.2f}" for w in summary["torsion_rad_s"])
    )


@opt.case_command
def modes(case: opt.CaseRef, *, as_json: bool = False) -> None:
    """Natural frequencies of the wing structure, in rad/s.

    Lists the uncoupled bending and torsion frequencies of the modal basis (closed forms for a
    uniform wing), the coupled Rayleigh-Ritz frequencies (eigenvalues of the modal M, K) and
    the beam finite-element frequencies (structure.n_elements elements) as a cross-check.
    """
    emit_or_show(modal_summary(case.load()), as_json, print_modes_table)
