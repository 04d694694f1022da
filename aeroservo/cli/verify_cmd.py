"""``aeroservo verify``: a controller file flown in the nonlinear march, with its report."""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import check_alpha_or_trim, emit_json, executor_options, rerun_recorder
from aeroservo.errors import CaseError

__all__ = ["verify"]

ControllerFileOpt = opt.option(
    Path,
    "--controller",
    "Controller file (aeroservo-controller JSON, e.g. from 'aeroservo design').",
)
ReportDirOpt = opt.option(
    Path, "--out", "Folder for the runs (netCDF), report.html, report.json and the screenshot."
)
VerifySpeedsOpt = opt.option(
    str | None,
    "--speeds",
    "Verification speeds, comma list or start:stop:step [m/s]. Default: the design's (its "
    "spec's ratios x the wing's flutter speed, in the controller file), else the default "
    "spec's ratios (1.23, 1.54, 1.85) x the wing's p-k flutter estimate.",
)
EnvelopeOpt = opt.option(
    str | None,
    "--envelope",
    "Certify the full-order linear closed loops continuously over VMIN:VMAX [m/s] ('auto': "
    "the design range widened 15 % above, CS 25.629, divergence-bounded).",
)
EnvelopeOnlyOpt = opt.option(
    bool, "--envelope-only", "With --envelope: the envelope certificate only, no marches."
)
SamplesOpt = opt.option(
    int,
    "--samples",
    "Monte Carlo samples of the certificate (with --envelope: over the envelope; else at "
    "the verification speeds; the design record's requirements) over the declared "
    "uncertainty (--uncertainty, else the default: EI, GJ +-10 %, mass +-5 %, actuator lag "
    "0-20 ms, sensor delay 0-1 step) [-]; 0: none.",
)
UncertaintyOpt = opt.option(
    Path | None,
    "--uncertainty",
    "TOML declaration of the parametric uncertainty (docs/verification.md, Monte Carlo).",
)
LadderSpeedOpt = opt.option(
    float | None,
    "--gust-ladder-speed",
    "Fly the CS 25.341(a) 1-cos amplitude ladder (gradients 9-107 m, 1 % to 100 % of the "
    "design gust) at this speed [m/s].",
)
LadderGradientsOpt = opt.option(
    str, "--gust-ladder-gradients-m", "The ladder's gust gradients H, a comma list [m]."
)
LadderFractionsOpt = opt.option(
    str,
    "--gust-ladder-fractions",
    "The ladder's amplitudes as fractions of each gradient's design gust U_ds, a comma list "
    "(>= 2; the smallest is the linearity reference) [-].",
)
LoadsSpeedOpt = opt.option(
    float | None,
    "--gust-loads-speed",
    "Fly the gust loads at this speed [m/s]: the CS 25.341(a) 1-cos gusts at the design gust "
    "(gradients as --gust-ladder-gradients-m) and von Karman turbulence at the speeds of "
    "--turbulence-speeds, open and closed loop, march beside linear (DIR/gust_loads.png).",
)
TurbulenceSpeedsOpt = opt.option(
    str,
    "--turbulence-speeds",
    "Turbulence speeds of --gust-loads-speed, a comma list [m/s], or 'auto': three in the gust "
    "band (from the gust-loads speed to the law's first band edge, else to the open-loop "
    "flutter speed) and one in every further band up to the highest verification speed.",
)
LoadsFractionOpt = opt.option(
    float,
    "--gust-loads-fraction",
    "Amplitude of --gust-loads-speed's 1-cos gusts as a fraction of each gradient's design "
    "gust U_ds, > 0 (1: the design gust; a design spec's gust_loads.surface_gust_fraction) [-].",
)
TurbulenceScaleOpt = opt.option(
    float, "--turbulence-scale-m", "Von Karman scale length of the turbulence runs [m]."
)
TurbulenceSigmaOpt = opt.option(
    float, "--turbulence-sigma-m-s", "RMS vertical gust velocity of the turbulence runs [m/s]."
)
TurbulenceDurationOpt = opt.option(
    float | None,
    "--turbulence-duration-s",
    "Length of each turbulence run [s]; default ten periods of the wing's lowest mode.",
)
KickOpt = opt.option(float, "--kick-deg", "Tip-twist kick at release [deg].")
GustSpeedOpt = opt.option(
    float | None, "--gust-speed", "Add a seeded von Karman gust run at this speed [m/s]."
)
GustSigmaOpt = opt.option(float, "--gust-sigma-m-s", "RMS gust velocity [m/s].")
RbmReductionOpt = opt.option(
    float | None,
    "--min-rbm-reduction",
    "Required RMS root-bending-moment reduction in the gust run (0.2 = 20 %).",
)
DecayToOpt = opt.option(
    float | None,
    "--require-decay-to",
    "Speeds above this need not decay (past the closed-loop flutter speed) [m/s].",
)
NoOpenLoopOpt = opt.option(bool, "--no-open-loop", "Skip the open-loop kick runs.")
LocusScalesOpt = opt.option(
    str,
    "--locus-scales",
    "Gain scales of the designed loop's root locus at each speed, start:stop:step or a comma "
    "list containing 1 (full-order models); 'none' skips it.",
)
SpeedRampOpt = opt.option(
    str | None,
    "--speed-ramp",
    "Fly a slow speed ramp VMIN:VMAX[:SECONDS] through every band switch and schedule range "
    "in the nonlinear march (SECONDS: the ramp's duration; default 20 flutter periods between "
    "band edges), light turbulence, the aileron limits active (DIR/speed_ramp.png).",
)
MarchWorkersOpt = opt.workers_option("the marches", "0 or absent: serially, in this process")
MarchSchedulerOpt = opt.scheduler_option("the marches")
NoScreenshotOpt = opt.option(bool, "--no-screenshot", "Do not run Chromium for the screenshot.")


VerifyDurationOpt = opt.option(
    float | None,
    "--duration-s",
    "Simulated time of each march [s]. Default: 4.5 periods of the wing's p-k flutter mode "
    "(1.46 s on luton1991, 0.41 s on goland), 1.5 s when it finds no flutter.",
)


@opt.case_command
def verify(
    case: opt.CaseRef,
    controller_file: ControllerFileOpt,
    out: ReportDirOpt,
    speeds: VerifySpeedsOpt = None,
    alpha_deg: opt.FixedAlphaDegOpt = None,
    trim_lift_N: opt.TrimLiftPerSpeedOpt = None,
    duration_s: VerifyDurationOpt = None,
    kick_deg: KickOpt = 0.2,
    gust_speed: GustSpeedOpt = None,
    gust_sigma: GustSigmaOpt = 1.0,
    gust_length: opt.GustLengthOpt = 100.0,
    gust_seed: opt.GustSeedOpt = 1,
    rbm_reduction: RbmReductionOpt = None,
    require_decay_to: DecayToOpt = None,
    no_open_loop: NoOpenLoopOpt = False,
    locus_scales: LocusScalesOpt = "0:1.5:0.25",
    workers: MarchWorkersOpt = None,
    scheduler: MarchSchedulerOpt = None,
    rerun: opt.RerunOpt = None,
    no_screenshot: NoScreenshotOpt = False,
    envelope: EnvelopeOpt = None,
    envelope_only: EnvelopeOnlyOpt = False,
    samples: SamplesOpt = 0,
    uncertainty: UncertaintyOpt = None,
    gust_ladder_speed: LadderSpeedOpt = None,
    gust_ladder_gradients: LadderGradientsOpt = "9,16.7,31,57.6,107",
    gust_ladder_fractions: LadderFractionsOpt = "0.01,0.03,0.1,0.3,1",
    gust_loads_speed: LoadsSpeedOpt = None,
    turbulence_speeds: TurbulenceSpeedsOpt = "auto",
    gust_loads_fraction: LoadsFractionOpt = 1.0,
    turbulence_scale_m: TurbulenceScaleOpt = 762.0,
    turbulence_sigma_m_s: TurbulenceSigmaOpt = 1.0,
    turbulence_duration_s: TurbulenceDurationOpt = None,
    speed_ramp: SpeedRampOpt = None,
    *,
    as_json: bool = False,
) -> None:
    """Verify a controller in the nonlinear march beside its linear closed loop.

    At each speed: kick runs closed and open loop (damping fitted from the march beside the
    linear closed-loop eigenvalue), optional gust runs, aileron limits active; pass/fail per
    requirement. With --envelope, first the envelope certificate (docs/verification.md):
    absolute and robust flutter speeds, the minimum damping curve, margins worst over the
    envelope. With --samples, a Monte Carlo clearance over the declared uncertainty
    (DIR/monte_carlo.png, resumable from DIR/monte_carlo/); with --gust-ladder-speed, the
    discrete-gust amplitude ladder (DIR/gust_ladder.png); with --gust-loads-speed, the gust
    loads: 1-cos gusts at the design gust and turbulence in the gust band and at every band
    of a banded law, open and closed loop, march beside linear, each surface against its
    limits (JSON 'gust' and 'turbulence' rows, DIR/gust_loads.png). Writes the report itself:
    DIR/report.html, DIR/report.json, DIR/report_screenshot.png and one netCDF file per run.
    Exit status 0 when every requirement is met, 1 when one is not (the report and JSON are
    still written), 2 on bad input.
    """
    from aeroservo.aeroelastic.flutter import parse_speeds
    from aeroservo.config import case_to_toml
    from aeroservo.controllers import load_controller
    from aeroservo.report import write_report
    from aeroservo.verify import GustCase, verification_report

    check_alpha_or_trim(alpha_deg, trim_lift_N)
    if envelope_only and envelope is None:
        raise CaseError("--envelope-only needs --envelope VMIN:VMAX (or auto)")
    if not controller_file.is_file():
        raise CaseError(f"--controller = {str(controller_file)!r}: no such file")
    ramp_range = None if speed_ramp is None else _ramp_range(speed_ramp)
    _check_robustness_options(  # before any march: a bad list costs nothing
        (samples, uncertainty),
        (gust_ladder_speed, gust_ladder_gradients, gust_ladder_fractions),
        (gust_loads_speed, turbulence_speeds, turbulence_scale_m, turbulence_sigma_m_s),
        (turbulence_duration_s, gust_loads_fraction),
    )
    wing = case.load()
    design = _design_defaults(controller_file)  # the design's speeds, trim, closed-loop flutter
    if require_decay_to is None:
        require_decay_to = design.get("require_decay_m_s")
    if alpha_deg is None and trim_lift_N is None:
        alpha_deg, trim_lift_N = design.get("alpha_deg"), design.get("trim_lift_N")
    if alpha_deg is None and trim_lift_N is None:  # the case's own trim (no thesis angle)
        from aeroservo.design.spec import Trim

        trim = Trim().for_case(wing)
        alpha_deg, trim_lift_N = trim.alpha_deg, trim.lift_N
    env_payload = None
    if envelope is not None:
        env_payload = _envelope(wing, controller_file, envelope, alpha_deg, trim_lift_N)
        if envelope_only:
            _finish_envelope_only(env_payload, out, as_json, getattr(wing, "name", ""))
            return
    if speeds is None:
        speeds = ",".join(f"{v:g}" for v in design.get("speeds_m_s") or _wing_speeds(wing))
    duration_s = _march_duration_s(duration_s, wing)
    values = _speeds(speeds, parse_speeds)
    scales = _scales(locus_scales)
    executor = executor_options(workers, scheduler)
    law = load_controller(controller_file, case=case_to_toml(wing))
    gusts = ()
    if gust_speed is not None:
        gusts = (
            GustCase(
                speed_m_s=gust_speed,
                intensity_m_s=gust_sigma,
                length_m=gust_length,
                seed=gust_seed,
                duration_s=duration_s,
                min_rbm_rms_reduction=rbm_reduction,
            ),
        )
    kwargs = dict(
        speeds_m_s=values,
        alpha_rad=None if alpha_deg is None else math.radians(alpha_deg),
        trim_lift_N=trim_lift_N,
        duration_s=duration_s,
        kick_tip_twist_rad=math.radians(kick_deg),
        gusts=gusts,
        open_loop=not no_open_loop,
        require_decay_m_s=require_decay_to,
        root_locus_scales=scales,
        executor=executor,
        out_dir=out,
    )
    n_runs = values.size * (1 if no_open_loop else 2) + 2 * len(gusts)
    result = _fly(wing, law, kwargs, rerun, n_runs, as_json)
    report = verification_report(
        result, controller=law, envelope=None if env_payload is None else env_payload["cert"]
    )
    extra = _robustness(
        wing,
        law,
        out,
        samples=samples,
        uncertainty=uncertainty,
        ladder_speed=gust_ladder_speed,
        ladder_lists=(gust_ladder_gradients, gust_ladder_fractions),
        loads=dict(
            speed_m_s=gust_loads_speed,
            turbulence_speeds=turbulence_speeds,
            scale_m=turbulence_scale_m,
            sigma_m_s=turbulence_sigma_m_s,
            duration_s=turbulence_duration_s,
            fraction=gust_loads_fraction,
            design=controller_file,
        ),
        trim=kwargs,
        executor=executor,
        as_json=as_json,
        envelope=_sample_envelope(controller_file, env_payload) if samples else None,
    )
    if ramp_range is not None:
        ramp = _speed_ramp(wing, law, out, ramp_range, kwargs, as_json)
        for key in ("rows", "notes", "failures", "figures"):
            extra[key] += ramp[key]
        extra["payload"] |= ramp["payload"]
    report = _extended_report(report, extra, controller_file, out)
    files = write_report(report, out, screenshot=not no_screenshot)
    payload = result.to_json()
    payload["report_html"] = str(files.html)
    payload["report_json"] = str(files.json)
    failures = [r["name"] for r in payload["runs"] if not r["passed"]]
    passed = bool(payload["all_passed"])
    if env_payload is not None:
        summary = env_payload["summary"]
        payload |= {k: summary[k] for k in ("envelope", "margins")}
        failures = summary["failures"] + failures
        passed = passed and summary["passed"]
    payload |= extra["payload"]
    failures += extra["failures"]
    passed = passed and not extra["failures"]
    payload["passed"], payload["failures"] = passed, failures
    _emit(payload, env_payload, files, as_json)
    if not passed:
        raise SystemExit(1)


def _extended_report(report, extra: dict, controller_file: Path, out: Path):
    """The verification report with the robustness checks' rows, notes, RMS tables and
    figures, and the controller file's name relative to the report."""
    return dataclasses.replace(
        report,
        requirements=report.requirements + extra["rows"],
        notes=report.notes + extra["notes"],
        gust_rms=report.gust_rms + extra.get("gust_rms", ()),
        attached_figures=report.attached_figures + extra["figures"],
        controller=None
        if report.controller is None
        else dataclasses.replace(
            report.controller, file_name=os.path.relpath(controller_file.resolve(), out.resolve())
        ),
    )


def _fly(wing, law, kwargs: dict, rerun, n_runs: int, as_json: bool):
    """The marches (:func:`aeroservo.verify.verify_controller`), with a progress bar unless
    ``--json``."""
    from aeroservo.verify import verify_controller

    with rerun_recorder(rerun) as recorder:
        if as_json:
            return verify_controller(wing, law, recorder=recorder, **kwargs)
        from rich.console import Console
        from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(
            TextColumn("verify {task.description}"),
            BarColumn(),
            TextColumn("{task.completed}/{task.total} runs"),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=True,
        ) as bar:
            task = bar.add_task("", total=n_runs)
            return verify_controller(
                wing,
                law,
                recorder=recorder,
                progress=lambda name, k, n: bar.update(task, completed=k, description=name),
                **kwargs,
            )


def _emit(payload: dict, env_payload, files, as_json: bool) -> None:
    """The JSON object, or a line per run and the verdict."""
    if as_json:
        emit_json(payload)
        return
    if env_payload is not None:
        _show_envelope(env_payload["summary"])
    for r in payload["runs"]:
        zl, zn = r["linear_damping_ratio"], r["nonlinear_damping_ratio"]
        typer.echo(
            f"{r['name']:>28}: zeta linear {_f(zl)} march {_f(zn)}, "
            f"aileron {r['max_aileron_deg']:.2f} deg, {r['max_aileron_rate_deg_s']:.1f} "
            f"deg/s: {'PASS' if r['passed'] else 'FAIL'}"
            + ("" if not r["reasons"] else f" ({'; '.join(r['reasons'])})")
        )
    runs = {r["name"] for r in payload["runs"]}
    for name in payload["failures"]:
        if name not in runs:  # the runs' lines say theirs
            typer.echo(f"FAIL: {name}")
    typer.echo(f"passed: {payload['passed']}; report {files.html}")


def _robustness(wing, law, out: Path, **given) -> dict:
    """``--samples`` (Monte Carlo) and ``--gust-ladder-speed``: JSON, failures, report rows
    and notes (the figures are written beside the report)."""
    from aeroservo.fileio import atomic_write
    from aeroservo.progress import progress_display
    from aeroservo.report.model import AttachedFigure, requirement

    got = {"payload": {}, "failures": [], "rows": (), "notes": (), "figures": ()}
    trim = given["trim"]
    trim_kw = {k: trim[k] for k in ("alpha_rad", "trim_lift_N") if trim.get(k) is not None}
    if given["samples"]:
        from aeroservo.verify.monte_carlo import monte_carlo_clearance
        from aeroservo.verify.uncertainty import UncertaintyDeclaration, load_uncertainty

        path = given["uncertainty"]
        declaration = UncertaintyDeclaration.default() if path is None else load_uncertainty(path)
        env = given["envelope"]
        over = env["range_m_s"]
        speeds = [float(v) for v in (env["design_speeds_m_s"] if over else trim["speeds_m_s"])]
        with progress_display(json_output=given["as_json"]) as progress:
            mc = monte_carlo_clearance(
                wing,
                law,
                declaration,
                n_samples=given["samples"],
                speeds_m_s=speeds,
                envelope_m_s=over,
                requirements=env["requirements"],
                linearize_kwargs=trim_kw,
                executor=given["executor"],
                work_dir=out / "monte_carlo",
                progress=progress,
            )
        figure = mc.write_histogram(out / "monte_carlo.png")
        js = mc.to_json()
        got["payload"]["monte_carlo"] = {
            k: js[k] for k in ("samples", "cleared_fraction", "confidence_interval", "worst")
        }
        low, high = js["confidence_interval"]
        listed = ", ".join(f"{v:g}" for v in speeds)
        scope = (
            f"each certified over the envelope {over[0]:g}-{over[1]:g} m/s"
            if over
            else f"certified at {listed} m/s only (not between them: give --envelope)"
        )
        row = requirement(
            "Monte Carlo: samples cleared (every sample)",
            achieved=js["cleared_fraction"],
            required=1.0,
            unit="-",
            where=f"{js['samples']} samples, 95 % interval {low:.2f}-{high:.2f}; {scope}",
        )
        got["rows"] += (row,)
        got["notes"] += (f"Monte Carlo histogram: {figure.name}",)
        got["figures"] += (
            AttachedFigure.from_png(
                "Monte Carlo clearance",
                figure.name,
                figure.read_bytes(),
                f"{js['samples']} samples: the worst normalised margin and the minimum damping "
                "ratio per sample, the requirement marked",
            ),
        )
        if not row.passed:
            got["failures"].append("monte_carlo_cleared_fraction")
    if given["ladder_speed"] is not None:
        from aeroservo.verify.ladder import gust_ladder, gust_ladder_png

        gradients, fractions = _ladder_lists(*given["ladder_lists"])
        with progress_display(json_output=given["as_json"]) as progress:
            ladder = gust_ladder(
                wing,
                law,
                given["ladder_speed"],
                gradients_m=gradients,
                fractions=fractions,
                executor=given["executor"],
                progress=progress,
                **trim_kw,
            )
        png = gust_ladder_png(ladder)
        figure = atomic_write(out / "gust_ladder.png", lambda tmp: tmp.write_bytes(png))
        got["payload"]["gust_ladder"] = ladder.to_json()
        for x in ladder.limits:
            top = max(r["fraction"] for r in ladder.rows if r["gradient_m"] == x["gradient_m"])
            reached = x["linear_up_to_fraction"]
            got["rows"] += (
                requirement(
                    f"gust ladder: linear to the design gust (H = {x['gradient_m']:g} m)",
                    achieved=0.0 if reached is None else reached,
                    required=top,
                    unit="U_ds",
                    where=f"{ladder.speed_m_s:g} m/s",
                    note=x["departure"],
                ),
            )
        got["notes"] += (f"gust ladder figure: {figure.name}",)
        got["figures"] += (
            AttachedFigure.from_png(
                "Gust amplitude ladder (CS 25.341(a))",
                figure.name,
                png,
                f"at {ladder.speed_m_s:g} m/s: peak root bending moment per unit gust velocity "
                "against the gust amplitude, linear prediction beside the march",
            ),
        )
        got["failures"] += ladder.failures
    if given["loads"]["speed_m_s"] is not None:
        _gust_loads(wing, law, out, given, trim_kw, got)
    return got


def _gust_loads(wing, law, out: Path, given: dict, trim_kw: dict, got: dict) -> None:
    """``--gust-loads-speed``: the ``gust`` and ``turbulence`` rows of the JSON, the report's
    rows and RMS tables, DIR/gust_loads.png."""
    from aeroservo.fileio import atomic_write
    from aeroservo.progress import progress_display
    from aeroservo.report.model import AttachedFigure
    from aeroservo.verify.gust_loads import gust_loads, gust_loads_png, gust_loads_report

    loads_given = given["loads"]
    speed = float(loads_given["speed_m_s"])
    text = str(loads_given["turbulence_speeds"]).strip().lower()
    if text == "auto":
        turbulence = _auto_turbulence_speeds(wing, law, speed, given, loads_given["design"])
    elif text in ("", "none"):
        turbulence = []
    else:
        turbulence = _numbers(loads_given["turbulence_speeds"], "--turbulence-speeds")
    gradients = _numbers(given["ladder_lists"][0], "--gust-ladder-gradients-m")
    with progress_display(json_output=given["as_json"]) as progress:
        loads = gust_loads(
            wing,
            law,
            speed,
            turbulence_speeds_m_s=turbulence,
            gradients_m=gradients,
            turbulence_sigma_m_s=float(loads_given["sigma_m_s"]),
            turbulence_scale_m=float(loads_given["scale_m"]),
            turbulence_duration_s=loads_given["duration_s"],
            fraction=float(loads_given["fraction"]),
            executor=given["executor"],
            progress=progress,
            **trim_kw,
        )
    png = gust_loads_png(loads)
    figure = atomic_write(out / "gust_loads.png", lambda tmp: tmp.write_bytes(png))
    js = loads.to_json()
    got["payload"]["gust"] = js.pop("gust")
    got["payload"]["turbulence"] = js.pop("turbulence")
    got["payload"]["gust_loads"] = js
    rows, tables = gust_loads_report(loads)
    got["rows"] += rows
    got["gust_rms"] = got.get("gust_rms", ()) + tables
    got["notes"] += (f"gust loads figure: {figure.name}",)
    got["figures"] += (
        AttachedFigure.from_png(
            "Gust loads (CS 25.341)",
            figure.name,
            png,
            f"1-cos gusts at {loads.fraction:g} U_ds at {loads.speed_m_s:g} m/s: peak root bending "
            "moment against the gradient, open and closed loop, linear beside the march; the "
            "load exceedance of the turbulence runs",
        ),
    )
    got["failures"] += loads.failures


def _auto_turbulence_speeds(wing, law, speed: float, given: dict, controller_file) -> list:
    """``--turbulence-speeds auto``: the gust band up to the law's first band edge (banded)
    or the open-loop flutter speed (the design record's, else the wing's p-k estimate), and
    every further band up to the highest verification speed."""
    from aeroservo.controllers import read_controller_file
    from aeroservo.verify.gust_loads import turbulence_speeds

    if getattr(law, "edges_m_s", ()):
        top = max(float(v) for v in given["trim"]["speeds_m_s"])
    else:
        record = read_controller_file(controller_file).design or {}
        top = (record.get("results") or {}).get("open_loop_flutter_speed_m_s")
        if top is None:
            from aeroservo.workflows.envelope import wing_estimate

            top = wing_estimate(wing).pk_flutter_speed_m_s
        if top is None:
            raise CaseError(
                "--turbulence-speeds auto: no open-loop flutter speed (design record, p-k "
                "estimate) bounds the gust band: give --turbulence-speeds [m/s]"
            )
    return turbulence_speeds(law, speed, float(top))


def _ramp_range(text: str) -> tuple[float, float, float | None]:
    """``--speed-ramp VMIN:VMAX[:SECONDS]``: the speeds [m/s] and the rate [m/s^2] (None: the
    default), else a one-line error."""
    try:
        values = [float(p) for p in text.split(":")]
    except ValueError:
        values = []
    if (
        len(values) not in (2, 3)
        or not all(math.isfinite(v) for v in values)
        or not (0 < values[0] < values[1] and (len(values) == 2 or values[2] > 0))
    ):
        raise CaseError(
            f"--speed-ramp = {text!r}: give VMIN:VMAX[:SECONDS] with 0 < VMIN < VMAX [m/s] and "
            "SECONDS > 0 (e.g. 60:120 or 60:120:30)"
        )
    rate = None if len(values) == 2 else (values[1] - values[0]) / values[2]
    return values[0], values[1], rate


def _speed_ramp(wing, law, out: Path, ramp_range: tuple, trim: dict, as_json: bool) -> dict:
    """``--speed-ramp``: the ramp (:func:`aeroservo.verify.ramp.fly_speed_ramp`), its JSON
    under ``ramp``, failures, report rows and the figure beside the report."""
    from aeroservo.fileio import atomic_write
    from aeroservo.progress import progress_display
    from aeroservo.report.model import AttachedFigure
    from aeroservo.verify.ramp import fly_speed_ramp, ramp_requirements, speed_ramp_png

    v_lo, v_hi, rate = ramp_range
    trim_kw = {k: trim[k] for k in ("alpha_rad", "trim_lift_N") if trim.get(k) is not None}
    if "trim_lift_N" in trim_kw:
        trim_kw.pop("alpha_rad", None)
    with progress_display(json_output=as_json) as progress:
        result = fly_speed_ramp(wing, law, v_lo, v_hi, rate_m_s2=rate, progress=progress, **trim_kw)
    png = speed_ramp_png(result)
    figure = atomic_write(out / "speed_ramp.png", lambda tmp: tmp.write_bytes(png))
    caption = (
        f"{v_lo:g} -> {v_hi:g} m/s at {result.ramp.rate_m_s2:.3g} m/s^2: speed, aileron and tip "
        "twist against time, band edges (red) and schedule speeds (grey) marked"
    )
    return {
        "payload": {"ramp": result.to_json()},
        "failures": result.failures,
        "rows": ramp_requirements(result),
        "notes": (f"speed ramp figure: {figure.name}", *result.notes),
        "figures": (AttachedFigure.from_png("Speed ramp", figure.name, png, caption),),
    }


def _check_robustness_options(mc: tuple, ladder: tuple, loads: tuple, extra: tuple) -> None:
    """The Monte Carlo's, the gust ladder's and the gust loads' options (``extra``: the
    turbulence duration and the gust loads' fraction), before any march: a one-line error
    naming the option (samples >= 0, speeds, lengths and fractions > 0 and finite,
    gradients 9-107 m)."""
    duration_s, fraction = extra
    samples, uncertainty = mc
    if samples < 0:
        raise CaseError(f"--samples = {samples}: must be >= 0")
    if uncertainty is not None and samples == 0:
        raise CaseError("--uncertainty needs --samples N (N > 0)")
    ladder_speed, gradients_text, fractions_text = ladder
    if ladder_speed is not None:
        _ladder_lists(gradients_text, fractions_text)
    speed_m_s, turbulence_text, scale_m, sigma_m_s = loads
    if speed_m_s is None:
        return
    _ladder_lists(gradients_text, "0.5,1")  # the gradients, as the ladder's
    if not (math.isfinite(speed_m_s) and speed_m_s > 0):
        raise CaseError(f"--gust-loads-speed = {speed_m_s!r}: must be a speed > 0 [m/s]")
    text = str(turbulence_text).strip().lower()
    if text not in ("auto", "", "none"):
        if not all(v > 0 for v in _numbers(turbulence_text, "--turbulence-speeds")):
            raise CaseError(f"--turbulence-speeds = {turbulence_text!r}: speeds must be > 0 [m/s]")
    names = (
        "--turbulence-scale-m",
        "--turbulence-sigma-m-s",
        "--turbulence-duration-s",
        "--gust-loads-fraction",
    )
    for name, value in zip(names, (scale_m, sigma_m_s, duration_s, fraction), strict=True):
        if value is not None and not (math.isfinite(value) and value > 0):
            raise CaseError(f"{name} = {value!r}: must be > 0 and finite")


def _ladder_lists(gradients_text: str, fractions_text: str) -> tuple[list, list]:
    """``--gust-ladder-gradients-m`` (CS 25.341(a): 9 to 107 m) and
    ``--gust-ladder-fractions`` (of U_ds, > 0, at least two), else a one-line error naming the
    option."""
    gradients = _numbers(gradients_text, "--gust-ladder-gradients-m")
    fractions = _numbers(fractions_text, "--gust-ladder-fractions")
    if not all(9.0 <= h <= 107.0 for h in gradients):
        raise CaseError(
            f"--gust-ladder-gradients-m = {gradients_text!r}: CS 25.341(a) gradients are 9 to 107 m"
        )
    if len(fractions) < 2 or not all(f > 0 for f in fractions):
        raise CaseError(
            f"--gust-ladder-fractions = {fractions_text!r}: give at least two amplitudes > 0 "
            "(fractions of U_ds)"
        )
    return gradients, fractions


def _numbers(text: str, option: str) -> list[float]:
    """A comma list of finite numbers (``"9,31,107"``), else a one-line error naming the
    option."""
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) for v in values):
        raise CaseError(f"{option} = {text!r}: give a comma list of numbers (e.g. 9,31,107)")
    return values


#: The default march: this many periods of the wing's p-k flutter mode (1.46 s on
#: luton1991, 19.3 rad/s; 0.41 s on Goland, 69.7 rad/s, whose 0.67 ms step makes each
#: second of march 1480 steps), the damping fit's record on the mode the law acts on.
DEFAULT_MARCH_FLUTTER_PERIODS = 4.5
#: ... and this when the p-k estimate finds no flutter below divergence [s].
FALLBACK_MARCH_DURATION_S = 1.5


def _march_duration_s(duration_s, wing) -> float:
    """``--duration-s`` checked, or the wing's default (:func:`_wing_duration_s`)."""
    if duration_s is None:
        duration_s = _wing_duration_s(wing)
    if not (math.isfinite(duration_s) and 0 < duration_s <= 60):
        raise CaseError(f"--duration-s = {duration_s!r}: allowed 0 < duration <= 60 s")
    return duration_s


def _wing_duration_s(wing) -> float:
    """``--duration-s`` when not given: :data:`DEFAULT_MARCH_FLUTTER_PERIODS` periods of the
    wing's p-k flutter mode, else :data:`FALLBACK_MARCH_DURATION_S`."""
    from aeroservo.workflows.envelope import wing_estimate

    omega = wing_estimate(wing).pk_flutter_frequency_rad_s
    if omega is None or not omega > 0:
        return FALLBACK_MARCH_DURATION_S
    return round(DEFAULT_MARCH_FLUTTER_PERIODS * 2.0 * math.pi / omega, 3)


def _wing_speeds(wing) -> list[float]:
    """The default spec's verification ratios x the wing's p-k flutter estimate, cut to the
    divergence-bounded limit."""
    from aeroservo.design.spec import parse_spec
    from aeroservo.workflows.envelope import cut_speeds, speed_limit, wing_estimate

    spec, est = parse_spec({}), wing_estimate(wing)
    if est.pk_flutter_speed_m_s is None:
        raise CaseError(
            "--speeds: the wing's p-k estimate finds no flutter below divergence and the "
            "controller file has no design record: give --speeds [m/s]"
        )
    asked = [round(r * est.pk_flutter_speed_m_s, 1) for r in spec.verification_flutter_ratios]
    limit = speed_limit(spec, est.divergence_speed_m_s)
    return cut_speeds(asked, limit, "verification speeds", "verification_flutter_ratios")[0] or [
        limit
    ]


def _sample_envelope(controller_file: Path, env_payload) -> dict:
    """What each Monte Carlo sample is certified against: the design record's requirements
    (as ``envelope_defaults`` reads them), over ``--envelope``'s range when it is given
    (``range_m_s`` None: at the verification speeds)."""
    from aeroservo.controllers import read_controller_file
    from aeroservo.design.spec import parse_spec
    from aeroservo.verify.envelope import EnvelopeRequirements

    if env_payload is not None:
        cert = env_payload["cert"]
        return {
            "range_m_s": (cert.v_min_m_s, cert.v_max_m_s),
            "design_speeds_m_s": list(cert.design_speeds_m_s),
            "requirements": cert.requirements,
        }
    record = read_controller_file(controller_file).design or {}
    spec = parse_spec(record["spec"]) if record.get("spec") else parse_spec({})
    return {"range_m_s": None, "requirements": EnvelopeRequirements.from_spec(spec)}


def _envelope(wing, controller_file: Path, text: str, alpha_deg, trim_lift_N) -> dict:
    """``--envelope``: the certificate and its JSON summary (the per-point rows left out)."""
    from aeroservo.config import case_to_toml
    from aeroservo.controllers import load_controller, read_controller_file
    from aeroservo.design.spec import Trim
    from aeroservo.verify.envelope import certify_envelope, envelope_defaults

    auto = text.strip().lower() == "auto"
    lo, hi = (None, None) if auto else _envelope_range(text)
    record = read_controller_file(controller_file).design or {}
    law = load_controller(controller_file, case=case_to_toml(wing))
    defaults = envelope_defaults(wing, record)
    if auto:
        lo, hi = defaults["v_min_m_s"], defaults["v_max_m_s"]
    trim = Trim(lift_N=trim_lift_N) if trim_lift_N is not None else Trim(alpha_deg=alpha_deg)
    cert = certify_envelope(
        wing,
        law,
        lo,
        hi,
        design_speeds_m_s=defaults["design_speeds_m_s"],
        requirements=defaults["requirements"],
        trim=trim,
    )
    summary = cert.to_json()
    summary.pop("points")
    summary["notes"] = list(defaults["notes"]) + summary["notes"]
    return {"cert": cert, "summary": summary, "law": law}


def _envelope_range(text: str) -> tuple[float, float]:
    parts = text.split(":")
    try:
        lo, hi = (float(p) for p in parts)
    except ValueError:
        raise CaseError(
            f"--envelope = {text!r}: give VMIN:VMAX [m/s] (e.g. 60:150) or auto"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise CaseError(f"--envelope = {text!r}: need finite speeds 0 < VMIN < VMAX [m/s]")
    return lo, hi


def _finish_envelope_only(env_payload: dict, out: Path, as_json: bool, case_name: str) -> None:
    from aeroservo.report import write_report
    from aeroservo.verify import envelope_report

    files = write_report(
        envelope_report(env_payload["cert"], controller=env_payload["law"], case_name=case_name),
        out,
        screenshot=False,
    )
    payload = dict(env_payload["summary"])
    payload["report_html"], payload["report_json"] = str(files.html), str(files.json)
    if as_json:
        emit_json(payload)
    else:
        _show_envelope(payload)
        typer.echo(f"passed: {payload['passed']}; report {files.html}")
    if not payload["passed"]:
        raise SystemExit(1)


def _show_envelope(summary: dict) -> None:
    env, m = summary["envelope"], summary["margins"]
    typer.echo(
        f"envelope {env['v_min_m_s']:.1f}..{env['v_max_m_s']:.1f} m/s, "
        f"{len(env['speeds_m_s'])} points: absolute flutter "
        f"{env['absolute_flutter_speed_m_s']}, robust flutter {env['robust_flutter_speed_m_s']} "
        f"m/s; worst GM {m['gain_margin_db']} dB, PM {m['phase_margin_deg']} deg, |S| peak "
        f"{m['sensitivity_peak_db']} dB, multiloop disk margin at the sensors "
        f"{m.get('multiloop_disk_margin_db')} dB"
    )
    for failure in summary["failures"]:
        typer.echo(f"  FAIL {failure}")


def _design_defaults(path: Path) -> dict:
    """The controller file's design defaults (``verification_defaults``), or {}."""
    from aeroservo.controllers import read_controller_file
    from aeroservo.workflows.envelope import verification_defaults

    return verification_defaults(read_controller_file(path).design) if path.is_file() else {}


def _f(x):
    return "  -   " if x is None else f"{x:+.4f}"


def _scales(text: str):
    """``--locus-scales``: ``none``, a comma list or ``start:stop:step`` (stop included)."""
    import numpy as np

    from aeroservo.verify.locus import check_scales

    if text.strip().lower() in ("", "none", "off"):
        return None
    try:
        if ":" in text:
            start, stop, step = (float(p) for p in text.split(":"))
            if not step > 0:
                raise ValueError
            values = np.arange(start, stop + 0.5 * step, step)
        else:
            values = np.array([float(p) for p in text.split(",") if p.strip()])
    except ValueError:
        raise CaseError(
            f"--locus-scales = {text!r}: give start:stop:step (e.g. 0:1.5:0.1), a comma list "
            "or none"
        ) from None
    try:
        return check_scales(np.round(values, 12))
    except CaseError:
        raise CaseError(
            f"--locus-scales = {text!r}: need >= 2 increasing scales >= 0 containing 1"
        ) from None


def _speeds(text: str, parse):
    """``"100,125,150"`` (one speed or more) or ``start:stop:step`` -> speeds [m/s]."""
    import numpy as np

    if ":" in text:
        return parse(text)
    try:
        values = np.array([float(p) for p in text.split(",") if p.strip()])
    except ValueError:
        raise CaseError(
            f"--speeds = {text!r}: give a comma list (e.g. 100,125,150) or start:stop:step [m/s]"
        ) from None
    if values.size == 0:
        raise CaseError(f"--speeds = {text!r}: give at least one speed > 0 [m/s], e.g. 100,125")
    if not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise CaseError(f"--speeds = {text!r}: speeds must be finite and > 0 [m/s]")
    return values
