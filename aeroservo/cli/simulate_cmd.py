"""``aeroservo simulate``: the coupled nonlinear time march (thesis section 4.5)."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import emit_or_show, parse_gains, rerun_recorder
from aeroservo.errors import ArgumentError
from aeroservo.progress import progress_display, stage_callback

__all__ = ["simulate", "run_simulation", "GUST_NAMES"]

#: CLI gust names -> gust registry kinds (aeroservo.aero.gusts.GUSTS).
GUST_NAMES = {
    "random": "random",
    "1-cos": "one_minus_cosine",
    "dryden": "dryden",
    "von-karman": "von_karman",
    "sharp-edged": "sharp_edged",
}

MarchTimeOpt = opt.option(float | None, "--duration-s", "Simulated time [s] (or --steps).")
StepsOpt = opt.option(int | None, "--steps", "Number of time steps (one UVLM step each).")
StartOpt = opt.option(
    str,
    "--start",
    "'static' (from the static equilibrium, developed wake) or 'rest' (impulsive start).",
)
ControlOpt = opt.option(
    str | None,
    "--control",
    "Control law: 'velocity' = thesis eq. 5.1, beta = G1 vdot + G2 phidot at 0.95 L.",
)
ControlOnOpt = opt.option(float, "--control-on-s", "Time at which the loop closes [s].")
ActuatorOmegaOpt = opt.option(
    float,
    "--actuator-omega-rad-s",
    "Second-order actuator natural frequency [rad/s]; 0 = none.",
)
ActuatorZetaOpt = opt.option(float, "--actuator-zeta", "Second-order actuator damping ratio [-].")
FlyControllerOpt = opt.option(
    Path | None,
    "--controller",
    "Fly the controller in this JSON file (aeroservo-controller; SI gains, sensors at 0.95 L); "
    "not with --control/--gains.",
)
GustStartOpt = opt.option(
    float, "--gust-start-s", "Time at which the gust reaches the root leading edge [s]."
)
MarchOutOpt = opt.option(
    Path | None,
    "--out",
    "Write the results (netCDF) here, atomically; checkpoints beside it.",
)
SpawnOpt = opt.option(bool, "--spawn", "Also open the Rerun viewer.")
ResumeMarchOpt = opt.option(bool, "--resume", "Continue from the checkpoint beside --out.")
CheckpointOpt = opt.option(int, "--checkpoint-every", "Steps between checkpoints (with --out).")


def _gust_factory(kind, speed_m_s, amplitude, length_m, seed, start_s):
    """``gust(dt_s, duration_s)`` for :func:`aeroservo.coupled.run_march`, or None."""
    if kind is None:
        return None
    if kind not in GUST_NAMES:
        raise ArgumentError(f"--gust = {kind!r}: choose from {sorted(GUST_NAMES)}")
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.aero.gusts import gust_for_run

    def gust(dt_s, duration_s):
        return gust_for_run(
            GUST_NAMES[kind],
            speed_m_s=speed_m_s,
            dt_s=dt_s,
            amplitude_m_s=amplitude,
            length_m=length_m,
            seed=seed,
            start_s=start_s,
            duration_s=duration_s,
        )

    return gust


def _controller(case, speed_m_s, control, gains, gain_convention, control_on_s, controller_file):
    """The law of ``--controller FILE`` (built once the step is known) or ``--control``."""
    if controller_file is not None:
        if control is not None or gains is not None:
            raise ArgumentError(
                "--controller FILE and --control/--gains are mutually exclusive; give one"
            )
        # imported here, not at the top: the CLI's start (every command registered) stays fast
        from aeroservo.config import case_to_toml
        from aeroservo.controllers import load_controller

        return lambda dt_s: load_controller(
            controller_file, case=case_to_toml(case), speed_m_s=speed_m_s, dt_s=dt_s
        )
    if control is None:
        return None
    if control != "velocity":
        raise ArgumentError(
            f"--control = {control!r}: the available law is 'velocity' (thesis eq. 5.1)"
        )
    if gains is None:
        raise ArgumentError("--control velocity needs --gains G1,G2")
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.aero import case_panel_chord_m
    from aeroservo.controllers import VelocityFeedback

    return VelocityFeedback.from_convention(
        gains[0],
        gains[1],
        gain_convention,
        speed_m_s=speed_m_s,
        panel_chord_m=case_panel_chord_m(case),
        on_time_s=control_on_s,
    )


def run_simulation(
    case,
    *,
    speed_m_s: float,
    alpha_deg: float,
    trim_lift_N: float | None = None,
    n_steps: int | None = None,
    duration_s: float | None = None,
    start: str = "static",
    disturb_twist_deg: float = 0.5,
    control: str | None = None,
    gains: tuple[float, float] | None = None,
    gain_convention: str = "si",
    control_on_s: float = 0.0,
    actuator_tau_s: float = 0.0,
    actuator_omega_rad_s: float = 0.0,
    actuator_zeta: float = 0.7,
    controller_file: Path | None = None,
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
    progress=None,
    fit_fraction: float = 0.5,
) -> dict:
    """Run one march and return the JSON summary (and write the requested files).

    The library does the work (:func:`aeroservo.coupled.run_march`,
    :func:`aeroservo.results.march_summary`); this turns options into its arguments.
    ``progress`` (:data:`aeroservo.progress.ProgressCallback`, optional) is called as
    ``progress("march", step, n_steps)``. With ``trim_lift_N`` the march flies at the angle
    that trims the wing to that lift (``alpha_deg`` is not used; the summary's ``alpha_deg`` is
    the trimmed angle).
    """
    # imported here, not at the top: the CLI's start (every command registered) stays fast
    from aeroservo.controllers import Actuator
    from aeroservo.coupled import Disturbance, run_march
    from aeroservo.results import march_summary, write_dataset_atomic

    if (n_steps is None) == (duration_s is None):
        raise ArgumentError("give exactly one of --steps N or --duration-s T")
    if resume and out is None:
        raise ArgumentError("--resume needs --out (the checkpoint lives beside the results file)")
    gust_field = _gust_factory(
        gust, speed_m_s, gust_amplitude_m_s, gust_length_m, gust_seed, gust_start_s
    )
    controller = _controller(
        case, speed_m_s, control, gains, gain_convention, control_on_s, controller_file
    )
    actuator = Actuator(
        time_constant_s=actuator_tau_s,
        max_deflection_rad=case.aileron.max_deflection_rad,
        max_rate_rad_s=case.aileron.max_rate_rad_s,
        natural_frequency_rad_s=actuator_omega_rad_s,
        damping_ratio=actuator_zeta,
    )
    checkpoint_path = str(out) + ".ckpt" if out is not None else None
    with rerun_recorder(rerun, spawn=spawn) as recorder:
        run = run_march(
            case,
            speed_m_s=speed_m_s,
            alpha_rad=math.radians(alpha_deg),
            trim_lift_N=trim_lift_N,
            n_steps=n_steps,
            duration_s=duration_s,
            gust=gust_field,
            controller=controller,
            curvature="nonlinear" if nonlinear else "linear",
            progress=stage_callback(progress, "march"),
            recorder=recorder,
            resume=resume,
            start=start,
            disturbance=Disturbance(tip_twist_rad=math.radians(disturb_twist_deg)),
            actuator=actuator,
            checkpoint_every=checkpoint_every if checkpoint_path else None,
            checkpoint_path=checkpoint_path,
        )
    if out is not None:
        write_dataset_atomic(run.result.dataset, out)
    summary = march_summary(run.result, fit_window=fit_fraction)
    law = run.settings.controller
    return {
        "case": case.name,
        "speed_m_s": speed_m_s,
        "alpha_deg": math.degrees(run.system.alpha_rad),
        "trim_lift_N": trim_lift_N,
        "dt_s": run.system.dt_s,
        "time_step": run.system.time_step.to_json(),
        "growth_rate_1_s": summary.growth_rate_1_s,
        "frequency_rad_s": summary.frequency_rad_s,
        "damping_ratio": summary.damping_ratio,
        "max_tip_bending_pct": summary.max_tip_bending_pct,
        "max_tip_twist_deg": summary.max_tip_twist_deg,
        "max_aileron_deg": summary.max_aileron_deg,
        "max_aileron_rate_deg_s": summary.max_aileron_rate_deg_s,
        "controller": None if law is None else law.kind,
        "steps": summary.steps,
        "completed": summary.completed,
        "stop_reason": summary.stop_reason,
        "out": None if out is None else str(out),
        "rerun": None if rerun is None else str(rerun),
    }


@opt.case_command
def simulate(
    case: opt.CaseRef,
    speed: opt.SpeedOpt,
    alpha_deg: opt.AlphaDegOpt = 0.0,
    trim_lift_N: opt.TrimLiftOpt = None,
    duration_s: MarchTimeOpt = None,
    steps: StepsOpt = None,
    start: StartOpt = "static",
    disturb_twist_deg: opt.DisturbTwistOpt = 0.5,
    control: ControlOpt = None,
    gains: opt.GainsOpt = None,
    gain_convention: opt.GainConventionOpt = "si",
    control_on_s: ControlOnOpt = 0.0,
    actuator_tau_s: opt.ActuatorTauOpt = 0.0,
    actuator_omega_rad_s: ActuatorOmegaOpt = 0.0,
    actuator_zeta: ActuatorZetaOpt = 0.7,
    controller_file: FlyControllerOpt = None,
    gust: opt.GustOpt = None,
    gust_amplitude_m_s: opt.GustAmplitudeOpt = 2.5,
    gust_length_m: opt.GustLengthOpt = 10.0,
    gust_seed: opt.GustSeedOpt = 0,
    gust_start_s: GustStartOpt = 0.0,
    nonlinear: opt.NonlinearOpt = False,
    out: MarchOutOpt = None,
    rerun: opt.RerunOpt = None,
    spawn: SpawnOpt = False,
    resume: ResumeMarchOpt = False,
    checkpoint_every: CheckpointOpt = 200,
    *,
    as_json: bool = False,
) -> None:
    """Coupled aeroelastic time march: growth rate [1/s] and frequency [rad/s] of tip twist."""
    wing = case.load()
    with progress_display(json_output=as_json) as progress:
        summary = run_simulation(
            wing,
            speed_m_s=speed,
            alpha_deg=alpha_deg,
            trim_lift_N=trim_lift_N,
            n_steps=steps,
            duration_s=duration_s,
            start=start,
            disturb_twist_deg=disturb_twist_deg,
            control=control,
            gains=None if gains is None else parse_gains(gains),
            gain_convention=gain_convention,
            control_on_s=control_on_s,
            actuator_tau_s=actuator_tau_s,
            actuator_omega_rad_s=actuator_omega_rad_s,
            actuator_zeta=actuator_zeta,
            controller_file=controller_file,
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
            progress=progress,
        )
    emit_or_show(summary, as_json, _show)


def _show(summary: dict) -> None:
    trim_lift_N = summary["trim_lift_N"]
    growth = summary["growth_rate_1_s"]
    verdict = (
        "n/a" if growth is None else ("unstable (growing)" if growth > 0 else "stable (decaying)")
    )
    ending = "completed" if summary["completed"] else "STOPPED: " + summary["stop_reason"]
    typer.echo(
        f"{summary['case']} at {summary['speed_m_s']:g} m/s, alpha {summary['alpha_deg']:.4g} deg"
        + ("" if trim_lift_N is None else f" (trimmed to {trim_lift_N:g} N)")
        + f": {summary['steps']} "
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
