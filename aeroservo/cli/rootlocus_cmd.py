"""``aeroservo rootlocus``: closed-loop eigenvalues under the thesis's velocity feedback.

The law of thesis eq. 5.1, ``beta = k (G1 vdot + G2 phidot)`` at 0.95 L, closes the loop on
the finite-difference linear model (:func:`aeroservo.linear.linearize.linearize`). With
``--scale`` the gain scale ``k`` runs over a grid at one speed; with ``--speeds`` the speed
runs over a grid with the gains fixed (``k = 1``).

The gain locus is computed on a balanced truncation of the aileron -> (vdot, phidot) channel
(the only channel the loop sees; the unstable part is kept exactly, the a-priori error bound
is reported) and checked at the largest scale against the eigenvalues of the full closed loop.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from aeroservo.cli.common import (
    CaseArg,
    GainConventionOpt,
    JsonOpt,
    NonlinearOpt,
    SetOpt,
    emit_json,
    load_case,
    parse_gains,
)
from aeroservo.errors import CaseError

__all__ = ["parse_grid", "rootlocus", "rootlocus_summary", "speed_locus_summary"]

#: Relative Hankel-value threshold of the balanced truncation before the gain locus: the
#: discarded tail then bounds the H-inf error of the channel at ~1e-6 of its Hankel norm
#: (luton1991, 100 m/s: 39 of 271 states on the coarse mesh), far below the loop gains used.
REDUCTION_HANKEL_TOL = 1e-6
#: The structural region: up to this multiple of the highest in-vacuo frequency.
REGION_FREQUENCY_FACTOR = 1.2
#: Upper frequency of the plotted s-plane window, as a multiple of the first torsion frequency
#: (the first bending and torsion branches, where flutter lives).
PLOT_FREQUENCY_FACTOR = 3.5


def parse_grid(text: str, name: str, *, positive: bool = False) -> np.ndarray:
    """``a:b:c`` (start, stop inclusive, step) or a comma list into an increasing array."""
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not (step > 0 and stop > start):
                raise ValueError
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            values = start + step * np.arange(n)
        else:
            values = np.array([float(p) for p in text.split(",")])
    except ValueError:
        raise CaseError(
            f"{name} = {text!r}: expected start:stop:step with step > 0 and stop > start, "
            "or a comma list"
        ) from None
    if values.size < 2 or not np.all(np.isfinite(values)) or np.any(np.diff(values) <= 0):
        raise CaseError(f"{name} = {text!r}: needs at least 2 finite, increasing values")
    if positive and np.any(values <= 0):
        raise CaseError(f"{name} = {text!r}: all values must be > 0")
    if not positive and np.any(values < 0):
        raise CaseError(f"{name} = {text!r}: scales must be >= 0")
    return values


def _si_gains(g1, g2, convention, speed_m_s, panel_chord_m):
    from aeroservo.controllers import VelocityFeedback

    law = VelocityFeedback.from_convention(
        g1, g2, convention, speed_m_s=speed_m_s, panel_chord_m=panel_chord_m
    )
    return law.g1_rad_per_m_s, law.g2_s


def _model(case, speed_m_s, alpha_deg, curvature):
    from aeroservo.linear.linearize import linearize

    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise CaseError(f"--speed = {speed_m_s!r}: must be a finite speed > 0 m/s")
    if not math.isfinite(alpha_deg):
        raise CaseError(f"--alpha-deg = {alpha_deg!r}: must be a finite angle")
    return linearize(
        case, speed_m_s=speed_m_s, alpha_rad=math.radians(alpha_deg), curvature=curvature
    )


def _region(case, model):
    from aeroservo.structure import build_modal_model

    freqs = np.asarray(build_modal_model(case).natural_frequencies_rad_s, dtype=float)
    return REGION_FREQUENCY_FACTOR * float(np.max(freqs)), freqs


def _circulation_scale(case, speed_m_s: float) -> float:
    """Circulation of unit incidence, pi V c [m^2/s] (state scaling of the mode share)."""
    return math.pi * speed_m_s * case.geometry.root_chord_m


def _branch_table(branches) -> list[dict]:
    table = []
    freq, zeta = branches.frequency_rad_s, branches.damping_ratio
    s = branches.continuous_eigenvalues
    for b in range(branches.n_branches):
        table.append(
            {
                "open_loop_frequency_rad_s": float(freq[0, b]),
                "open_loop_damping_ratio": float(zeta[0, b]),
                "frequency_rad_s": freq[:, b].tolist(),
                "damping_ratio": zeta[:, b].tolist(),
                "growth_rate_1_s": s[:, b].real.tolist(),
            }
        )
    return table


def rootlocus_summary(
    case,
    speed_m_s: float,
    alpha_deg: float,
    gains: tuple[float, float],
    scales: np.ndarray,
    *,
    gain_convention: str = "si",
    curvature: str = "linear",
    reduce: bool = True,
    out: Path | None = None,
    actuator_time_constant_s: float = 0.0,
) -> dict:
    """Gain-scale root locus at one speed; a plain dict with the keys of ``--json``."""
    from aeroservo.aeroelastic.velocity_locus import (
        structural_mode_mask,
        velocity_feedback_locus,
        velocity_feedback_plant,
    )
    from aeroservo.figures.rootlocus import plot_root_locus
    from aeroservo.lti.reduction import balanced_truncation
    from aeroservo.lti.rootlocus import closed_loop_matrix

    model = _model(case, speed_m_s, alpha_deg, curvature)
    panel_chord_m = case.geometry.root_chord_m / case.discretisation.n_chord
    g1, g2 = _si_gains(gains[0], gains[1], gain_convention, speed_m_s, panel_chord_m)
    plant = velocity_feedback_plant(model.system, actuator_time_constant_s)
    bound, n_full = 0.0, plant.nstates
    if reduce:
        reduced = balanced_truncation(plant, hankel_tol=REDUCTION_HANKEL_TOL)
        loop_plant, bound = reduced.system, reduced.error_bound
    else:
        loop_plant = plant
    _, freqs = _region(case, model)
    # The structural branches: chosen on the full model by eigenvector share, then the
    # nearest eigenvalue of the loop plant (the reduced one keeps them to ~1e-6).
    A_full = np.asarray(model.system.A)
    values, vectors = np.linalg.eig(A_full)
    mask = structural_mode_mask(
        values, vectors, model.system.state_labels, model.n_q, _circulation_scale(case, speed_m_s)
    )
    targets = values[mask]

    def select(eigenvalues):
        chosen = np.zeros(np.size(eigenvalues), dtype=bool)
        for z in targets:
            chosen[int(np.argmin(np.abs(np.asarray(eigenvalues) - z)))] = True
        return chosen

    locus = velocity_feedback_locus(loop_plant, g1, g2, scales, select=select)
    branches = locus.branches
    s = branches.continuous_eigenvalues
    # Check the tracked branches at the largest scale against the full closed loop.
    full = np.linalg.eigvals(closed_loop_matrix(plant, float(scales[-1]) * np.array([[g1, g2]])))
    with np.errstate(divide="ignore"):
        s_full = np.log(full.astype(complex)) / model.dt_s
    check = max(float(np.min(np.abs(s_full - value)) / max(abs(value), 1e-12)) for value in s[-1])
    zeta = branches.damping_ratio
    payload = {
        "case": case.name,
        "speed_m_s": speed_m_s,
        "alpha_deg": alpha_deg,
        "gains": list(gains),
        "gain_convention": gain_convention,
        "actuator_time_constant_s": actuator_time_constant_s,
        "g1_rad_per_m_s": g1,
        "g2_s": g2,
        "dt_s": model.dt_s,
        "n_states_full": n_full,
        "n_states_locus": loop_plant.nstates,
        "reduction_error_bound": bound,
        "full_model_check_rel": check,
        "scale": scales.tolist(),
        "branches": _branch_table(branches),
        "min_damping_ratio": np.min(zeta, axis=1).tolist(),
        "stable": locus.stable.tolist(),
        "stabilising_scale_range": [list(iv) for iv in locus.stable_intervals],
        "stability_changes": [{"scale": c.scale, "becomes": c.becomes} for c in locus.changes],
        "out": None if out is None else str(out),
    }
    if out is not None:
        top = PLOT_FREQUENCY_FACTOR * float(np.sort(freqs)[1])
        reals = s.real[np.abs(s.imag) <= top]
        left = min(-0.5, 1.1 * float(np.min(reals))) if reals.size else -10.0
        plot_root_locus(
            locus,
            out,
            title=f"{case.name} {speed_m_s:g} m/s, G = ({gains[0]:g}, {gains[1]:g}) "
            f"{gain_convention}, k = {scales[0]:g}..{scales[-1]:g}",
            continuous_plane=True,
            limits=(max(left, -0.6 * top), 0.25 * top, -0.02 * top, top),
        )
    return payload


def speed_locus_summary(
    case,
    speeds: np.ndarray,
    alpha_deg: float,
    gains: tuple[float, float],
    *,
    gain_convention: str = "si",
    curvature: str = "linear",
    out: Path | None = None,
    progress=None,
    actuator_time_constant_s: float = 0.0,
) -> dict:
    """Closed-loop eigenvalues against speed with fixed gains (``k = 1``)."""
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask, velocity_feedback_plant
    from aeroservo.lti.rootlocus import closed_loop_matrix
    from aeroservo.lti.tracking import track_eigenvalues

    panel_chord_m = case.geometry.root_chord_m / case.discretisation.n_chord
    items, dt_list, si = [], [], []
    for i, speed in enumerate(speeds):
        model = _model(case, float(speed), alpha_deg, curvature)
        g1, g2 = _si_gains(gains[0], gains[1], gain_convention, float(speed), panel_chord_m)
        si.append((g1, g2))
        plant = velocity_feedback_plant(model.system, actuator_time_constant_s)
        A_cl = closed_loop_matrix(plant, [[g1, g2]])
        values, vectors = np.linalg.eig(A_cl)
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.log(values.astype(complex)) / model.dt_s
        # Eigenvalues in s differ in dt from speed to speed: track in the s-plane.
        items.append((s, vectors))
        if i == 0:
            first = structural_mode_mask(
                values,
                vectors,
                model.system.state_labels,
                model.n_q,
                _circulation_scale(case, float(speed)),
            )
        dt_list.append(model.dt_s)
        if progress:
            progress(i + 1, len(speeds))
    _, freqs = _region(case, None)
    finite = [(np.where(np.isfinite(s), s, -1e9), v) for s, v in items]
    branches = track_eigenvalues(finite, speeds, select=lambda values: first)
    zeta = branches.damping_ratio
    growth = branches.growth_rate_1_s
    flutter = branches.first_instability("growth_rate")
    payload = {
        "case": case.name,
        "speeds_m_s": speeds.tolist(),
        "alpha_deg": alpha_deg,
        "gains": list(gains),
        "gain_convention": gain_convention,
        "actuator_time_constant_s": actuator_time_constant_s,
        "si_gains": [list(g) for g in si],
        "dt_s": dt_list,
        "branches": [
            {
                "frequency_rad_s": branches.frequency_rad_s[:, b].tolist(),
                "damping_ratio": zeta[:, b].tolist(),
                "growth_rate_1_s": growth[:, b].tolist(),
            }
            for b in range(branches.n_branches)
        ],
        "min_damping_ratio": np.min(zeta, axis=1).tolist(),
        "first_unstable_speed_m_s": None if flutter is None else flutter[0],
        "out": None if out is None else str(out),
    }
    if out is not None:
        _plot_speed_locus(
            branches,
            speeds,
            out,
            f"{case.name}: G = ({gains[0]:g}, {gains[1]:g}) "
            f"{gain_convention}, speed {speeds[0]:g}-{speeds[-1]:g} m/s",
            top=PLOT_FREQUENCY_FACTOR * float(np.sort(freqs)[1]),
        )
    return payload


def _plot_speed_locus(branches, speeds, path: Path, title: str, top: float) -> None:
    import os
    import tempfile

    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    target = Path(path)
    if not target.parent.is_dir():
        raise CaseError(f"--out = {str(target)!r}: folder {str(target.parent)!r} does not exist")
    fig = Figure(figsize=(10.0, 4.5))
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    s = branches.continuous_eigenvalues
    for b in range(branches.n_branches):
        if np.min(branches.frequency_rad_s[:, b]) > top:
            continue
        ax1.plot(s[:, b].real, s[:, b].imag, ".-", lw=1.0, ms=3)
        ax2.plot(speeds, branches.damping_ratio[:, b], ".-", lw=1.0, ms=3)
    ax1.axvline(0.0, color="k", ls="--", lw=0.8)
    ax1.set_ylim(-0.02 * top, top)
    ax1.set_xlabel("Re s [1/s]")
    ax1.set_ylabel("Im s [rad/s]")
    ax1.grid(True, lw=0.3)
    ax2.axhline(0.0, color="k", ls="--", lw=0.8)
    ax2.set_ylim(-0.1, 0.5)
    ax2.set_xlabel("speed [m/s]")
    ax2.set_ylabel("damping ratio [-]")
    ax2.grid(True, lw=0.3)
    fig.suptitle(title)
    fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            fig.savefig(handle, format="png", dpi=120)
        os.replace(tmp, target)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def rootlocus(
    case: CaseArg,
    gains: Annotated[
        str,
        typer.Option(
            "--gains",
            help="G1,G2 of beta = k (G1 vdot + G2 phidot) at 0.95 L; SI: G1 [rad/(m/s)], "
            "G2 [s] (see --gain-convention).",
        ),
    ],
    speed: Annotated[
        float | None, typer.Option("--speed", help="Freestream speed [m/s] (gain locus).")
    ] = None,
    alpha_deg: Annotated[
        float, typer.Option("--alpha-deg", help="Root angle of attack [deg].")
    ] = 0.0,
    gain_convention: GainConventionOpt = "si",
    scale: Annotated[
        str, typer.Option("--scale", help="Gain scales k [-]: start:stop:step or a comma list.")
    ] = "0:10:0.1",
    speeds: Annotated[
        str | None,
        typer.Option(
            "--speeds",
            help="Speed locus instead [m/s]: start:stop:step or a comma list (gains fixed, k = 1).",
        ),
    ] = None,
    full: Annotated[
        bool,
        typer.Option("--full", help="Gain locus on the full model (no balanced truncation)."),
    ] = False,
    actuator_tau_s: Annotated[
        float,
        typer.Option(
            "--actuator-tau-s",
            help="First-order actuator lag between command and aileron [s]; 0 = ideal.",
            min=0.0,
        ),
    ] = 0.0,
    nonlinear: NonlinearOpt = False,
    out: Annotated[
        Path | None, typer.Option("--out", help="Write the root-locus figure (PNG) here.")
    ] = None,
    overrides: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Root locus of the thesis's velocity feedback on the linear model (gain scale or speed)."""
    wing = load_case(case, overrides)
    g = parse_gains(gains)
    from aeroservo.controllers.laws import GAIN_CONVENTIONS

    if gain_convention not in GAIN_CONVENTIONS:
        raise CaseError(
            f"--gain-convention = {gain_convention!r}: choose from {list(GAIN_CONVENTIONS)}"
        )
    curvature = "nonlinear" if nonlinear else "linear"
    if speeds is not None:
        grid = parse_grid(speeds, "--speeds", positive=True)
        progress_bar = None
        if not as_json:
            from rich.console import Console
            from rich.progress import Progress

            progress_bar = Progress(transient=True, console=Console(stderr=True))
        if progress_bar is not None:
            with progress_bar:
                task = progress_bar.add_task("linearise", total=grid.size)
                summary = speed_locus_summary(
                    wing,
                    grid,
                    alpha_deg,
                    g,
                    gain_convention=gain_convention,
                    curvature=curvature,
                    out=out,
                    progress=lambda k, n: progress_bar.update(task, completed=k),
                    actuator_time_constant_s=actuator_tau_s,
                )
        else:
            summary = speed_locus_summary(
                wing,
                grid,
                alpha_deg,
                g,
                gain_convention=gain_convention,
                curvature=curvature,
                out=out,
                actuator_time_constant_s=actuator_tau_s,
            )
        if as_json:
            emit_json(summary)
            return
        typer.echo(
            f"{summary['case']}, G = {gains} ({gain_convention}): min damping ratio per speed "
            + ", ".join(
                f"{v:g}: {z:+.4f}"
                for v, z in zip(summary["speeds_m_s"], summary["min_damping_ratio"], strict=True)
            )
        )
        return
    if speed is None:
        raise CaseError("give --speed V (gain locus) or --speeds a:b:c (speed locus)")
    grid = parse_grid(scale, "--scale")
    summary = rootlocus_summary(
        wing,
        speed,
        alpha_deg,
        g,
        grid,
        gain_convention=gain_convention,
        curvature=curvature,
        reduce=not full,
        out=out,
        actuator_time_constant_s=actuator_tau_s,
    )
    if as_json:
        emit_json(summary)
        return
    ranges = summary["stabilising_scale_range"]
    typer.echo(
        f"{summary['case']} at {speed:g} m/s, G = {gains} ({gain_convention}): open-loop min "
        f"damping {summary['min_damping_ratio'][0]:+.4f}; stable for k in "
        + (", ".join(f"[{a:.4g}, {b:.4g}]" for a, b in ranges) if ranges else "none of the grid")
    )
