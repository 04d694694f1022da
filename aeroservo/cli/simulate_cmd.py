"""``aeroservo simulate``: the coupled nonlinear time march (thesis section 4.5)."""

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
    SpeedOpt,
    emit_json,
    load_case,
    parse_gains,
)
from aeroservo.errors import CaseError

__all__ = ["simulate", "run_simulation", "GUST_NAMES"]

#: CLI gust names -> gust registry kinds (aeroservo.aero.gusts.GUSTS).
GUST_NAMES = {
    "random": "random",
    "1-cos": "one_minus_cosine",
    "dryden": "dryden",
    "von-karman": "von_karman",
    "sharp-edged": "sharp_edged",
}


def _make_gust(
    kind: str | None,
    speed_m_s: float,
    dt_s: float,
    amplitude: float,
    length_m: float,
    seed: int,
    start_s: float,
    duration_s: float,
):
    if kind is None:
        return None
    from aeroservo.aero.gusts import make_gust

    if kind not in GUST_NAMES:
        raise CaseError(f"--gust = {kind!r}: choose from {sorted(GUST_NAMES)}")
    registry_kind = GUST_NAMES[kind]
    if registry_kind == "random":
        params = dict(
            max_velocity_m_s=amplitude, speed_m_s=speed_m_s, dt_s=dt_s, seed=seed, start_s=start_s
        )
    elif registry_kind == "one_minus_cosine":
        params = dict(
            gradient_length_m=length_m,
            amplitude_m_s=amplitude,
            speed_m_s=speed_m_s,
            start_s=start_s,
        )
    elif registry_kind == "sharp_edged":
        params = dict(amplitude_m_s=amplitude, speed_m_s=speed_m_s, start_s=start_s)
    else:
        params = dict(
            sigma_m_s=amplitude,
            length_scale_m=length_m,
            speed_m_s=speed_m_s,
            seed=seed,
            duration_s=duration_s + 1.0,
            start_s=start_s,
        )
    return make_gust(registry_kind, **params)


def run_simulation(
    case,
    *,
    speed_m_s: float,
    alpha_deg: float,
    n_steps: int | None = None,
    duration_s: float | None = None,
    start: str = "static",
    disturb_twist_deg: float = 0.5,
    control: str | None = None,
    gains: tuple[float, float] | None = None,
    gain_convention: str = "si",
    control_on_s: float = 0.0,
    actuator_tau_s: float = 0.0,
    gust: str | None = None,
    gust_amplitude_m_s: float = 2.5,
    gust_length_m: float = 10.0,
    gust_seed: int = 0,
    gust_start_s: float = 0.0,
    nonlinear: bool = False,
    out: Path | None = None,
    rerun: Path | None = None,
    spawn: bool = False,
    resume: bool = False,
    checkpoint_every: int = 200,
    progress: bool = True,
    fit_fraction: float = 0.5,
) -> dict:
    """Run one march and return the JSON summary (and write the requested files)."""
    from aeroservo.controllers import Actuator, VelocityFeedback
    from aeroservo.coupled.march import Disturbance, MarchSettings, simulate
    from aeroservo.coupled.system import AeroelasticSystem
    from aeroservo.results import dominant_mode, write_dataset_atomic

    if (n_steps is None) == (duration_s is None):
        raise CaseError("give exactly one of --steps N or --duration-s T")
    if resume and out is None:
        raise CaseError("--resume needs --out (the checkpoint lives beside the results file)")
    curvature = "nonlinear" if nonlinear else "linear"
    alpha_rad = math.radians(alpha_deg)
    probe = AeroelasticSystem(case, speed_m_s=speed_m_s, alpha_rad=alpha_rad, curvature=curvature)
    dt_s = probe.dt_s
    if duration_s is not None:
        if not (math.isfinite(duration_s) and duration_s > 0):
            raise CaseError(f"--duration-s = {duration_s!r}: must be > 0")
        n_steps = max(1, int(round(duration_s / dt_s)))
    if not (isinstance(n_steps, int) and n_steps >= 1):
        raise CaseError(f"--steps = {n_steps!r}: must be an integer >= 1")
    gust_field = _make_gust(
        gust,
        speed_m_s,
        dt_s,
        gust_amplitude_m_s,
        gust_length_m,
        gust_seed,
        gust_start_s,
        n_steps * dt_s,
    )
    system = (
        probe
        if gust_field is None
        else AeroelasticSystem(
            case, speed_m_s=speed_m_s, alpha_rad=alpha_rad, gust=gust_field, curvature=curvature
        )
    )
    controller = None
    if control is not None:
        if control != "velocity":
            raise CaseError(
                f"--control = {control!r}: the available law is 'velocity' (thesis eq. 5.1)"
            )
        if gains is None:
            raise CaseError("--control velocity needs --gains G1,G2")
        controller = VelocityFeedback.from_convention(
            gains[0],
            gains[1],
            gain_convention,
            speed_m_s=speed_m_s,
            panel_chord_m=system.panel_chord_m,
            on_time_s=control_on_s,
        )
    actuator = Actuator(
        time_constant_s=actuator_tau_s,
        max_deflection_rad=case.aileron.max_deflection_rad,
        max_rate_rad_s=case.aileron.max_rate_rad_s,
    )
    checkpoint_path = str(out) + ".ckpt" if out is not None else None
    settings = MarchSettings(
        n_steps=n_steps,
        start=start,
        disturbance=Disturbance(tip_twist_rad=math.radians(disturb_twist_deg)),
        controller=controller,
        actuator=actuator,
        checkpoint_every=checkpoint_every if checkpoint_path else None,
        checkpoint_path=checkpoint_path,
    )
    recorder = None
    if rerun is not None:
        from aeroservo.recording import RunRecorder

        recorder = RunRecorder(str(rerun), spawn=spawn)
        recorder.open()
    try:
        if progress:
            from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

            with Progress(
                TextColumn("simulate"),
                BarColumn(),
                TextColumn("{task.completed}/{task.total} steps"),
                TimeRemainingColumn(),
                transient=True,
            ) as bar:
                task = bar.add_task("march", total=n_steps)
                result = simulate(
                    system,
                    settings,
                    recorder=recorder,
                    resume=resume,
                    progress=lambda k, n: bar.update(task, completed=k),
                )
        else:
            result = simulate(system, settings, recorder=recorder, resume=resume)
    finally:
        if recorder is not None:
            recorder.close()
    ds = result.dataset
    if out is not None:
        write_dataset_atomic(ds, out)
    t = ds["time"].values
    twist = ds["tip_twist_rad"].values
    fit = None
    if t.size >= 16:
        try:
            fit = dominant_mode(t, twist, fit_window=fit_fraction)
        except Exception:  # noqa: BLE001 - a fit failure must not lose the run
            fit = None
    return {
        "case": case.name,
        "speed_m_s": speed_m_s,
        "alpha_deg": alpha_deg,
        "dt_s": dt_s,
        "time_step": probe.time_step.to_json(),
        "growth_rate_1_s": None if fit is None else fit.growth_rate_1_s,
        "frequency_rad_s": None if fit is None else fit.frequency_rad_s,
        "damping_ratio": None if fit is None else fit.damping_ratio,
        "max_tip_bending_pct": float(np.max(np.abs(ds["tip_bending_pct"].values))),
        "max_tip_twist_deg": float(np.degrees(np.max(np.abs(twist)))),
        "max_aileron_deg": float(np.degrees(np.max(np.abs(ds["aileron_deflection_rad"].values)))),
        "steps": result.steps,
        "completed": result.completed,
        "stop_reason": result.stop_reason,
        "out": None if out is None else str(out),
        "rerun": None if rerun is None else str(rerun),
    }


def simulate(
    case: CaseArg,
    speed: SpeedOpt,
    alpha_deg: Annotated[
        float, typer.Option("--alpha-deg", help="Root angle of attack [deg].")
    ] = 0.0,
    duration_s: Annotated[
        float | None, typer.Option("--duration-s", help="Simulated time [s] (or --steps).")
    ] = None,
    steps: Annotated[
        int | None, typer.Option("--steps", help="Number of time steps (one UVLM step each).")
    ] = None,
    start: Annotated[
        str,
        typer.Option(
            "--start",
            help="'static' (from the static equilibrium, developed wake) or 'rest' "
            "(impulsive start).",
        ),
    ] = "static",
    disturb_twist_deg: Annotated[
        float,
        typer.Option(
            "--disturb-twist-deg",
            help="Initial extra tip twist through the first torsion mode [deg].",
        ),
    ] = 0.5,
    control: Annotated[
        str | None,
        typer.Option(
            "--control",
            help="Control law: 'velocity' = thesis eq. 5.1, beta = G1 vdot + G2 phidot at 0.95 L.",
        ),
    ] = None,
    gains: Annotated[
        str | None,
        typer.Option(
            "--gains",
            help="G1,G2 of the velocity law; SI: G1 [rad/(m/s)], G2 [s] (see --gain-convention).",
        ),
    ] = None,
    gain_convention: GainConventionOpt = "si",
    control_on_s: Annotated[
        float, typer.Option("--control-on-s", help="Time at which the loop closes [s].")
    ] = 0.0,
    actuator_tau_s: Annotated[
        float, typer.Option("--actuator-tau-s", help="First-order actuator lag [s]; 0 = ideal.")
    ] = 0.0,
    gust: Annotated[
        str | None,
        typer.Option("--gust", help="random | 1-cos | dryden | von-karman | sharp-edged."),
    ] = None,
    gust_amplitude_m_s: Annotated[
        float,
        typer.Option(
            "--gust-amplitude-m-s",
            help="random: max |w| [m/s]; 1-cos/sharp-edged: peak [m/s]; "
            "dryden/von-karman: sigma [m/s].",
        ),
    ] = 2.5,
    gust_length_m: Annotated[
        float,
        typer.Option(
            "--gust-length-m",
            help="1-cos: gradient length H [m]; dryden/von-karman: turbulence scale L [m].",
        ),
    ] = 10.0,
    gust_seed: Annotated[
        int, typer.Option("--gust-seed", help="Seed of random gusts and turbulence.")
    ] = 0,
    gust_start_s: Annotated[
        float,
        typer.Option(
            "--gust-start-s", help="Time at which the gust reaches the root leading edge [s]."
        ),
    ] = 0.0,
    nonlinear: NonlinearOpt = False,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out", help="Write the results (netCDF) here, atomically; checkpoints beside it."
        ),
    ] = None,
    rerun: Annotated[
        Path | None,
        typer.Option(
            "--rerun", help="Write a Rerun recording (.rrd) of the wing, wake and series."
        ),
    ] = None,
    spawn: Annotated[bool, typer.Option("--spawn", help="Also open the Rerun viewer.")] = False,
    resume: Annotated[
        bool, typer.Option("--resume", help="Continue from the checkpoint beside --out.")
    ] = False,
    checkpoint_every: Annotated[
        int, typer.Option("--checkpoint-every", help="Steps between checkpoints (with --out).")
    ] = 200,
    overrides: SetOpt = None,
    as_json: JsonOpt = False,
) -> None:
    """Coupled aeroelastic time march: growth rate [1/s] and frequency [rad/s] of tip twist."""
    wing = load_case(case, overrides)
    summary = run_simulation(
        wing,
        speed_m_s=speed,
        alpha_deg=alpha_deg,
        n_steps=steps,
        duration_s=duration_s,
        start=start,
        disturb_twist_deg=disturb_twist_deg,
        control=control,
        gains=None if gains is None else parse_gains(gains),
        gain_convention=gain_convention,
        control_on_s=control_on_s,
        actuator_tau_s=actuator_tau_s,
        gust=gust,
        gust_amplitude_m_s=gust_amplitude_m_s,
        gust_length_m=gust_length_m,
        gust_seed=gust_seed,
        gust_start_s=gust_start_s,
        nonlinear=nonlinear,
        out=out,
        rerun=rerun,
        spawn=spawn,
        resume=resume,
        checkpoint_every=checkpoint_every,
        progress=not as_json,
    )
    if as_json:
        emit_json(summary)
        return
    growth = summary["growth_rate_1_s"]
    verdict = (
        "n/a" if growth is None else ("unstable (growing)" if growth > 0 else "stable (decaying)")
    )
    ending = "completed" if summary["completed"] else "STOPPED: " + summary["stop_reason"]
    typer.echo(
        f"{summary['case']} at {speed:g} m/s, alpha {alpha_deg:g} deg: {summary['steps']} "
        f"steps of {summary['dt_s'] * 1e3:.3f} ms, {ending}"
    )
    typer.echo(f"time step: {summary['time_step']['reason']}")
    if growth is not None:
        typer.echo(
            f"tip twist: growth rate {growth:+.4f} 1/s at "
            f"{summary['frequency_rad_s']:.3f} rad/s -> {verdict}"
        )
    typer.echo(
        f"max |tip bending| {summary['max_tip_bending_pct']:.3f} % span, max |tip twist| "
        f"{summary['max_tip_twist_deg']:.3f} deg, "
        f"max |aileron| {summary['max_aileron_deg']:.3f} deg"
    )
    if summary["out"]:
        typer.echo(f"results: {summary['out']}")
