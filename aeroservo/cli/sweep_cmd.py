"""``aeroservo sweep``: one analysis at every point of a grid over case keys (dask)."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import emit_json, executor_options, parse_gains
from aeroservo.errors import CaseError
from aeroservo.progress import progress_display, stage_callback

__all__ = ["sweep", "WorkersOpt", "SchedulerOpt"]

WorkersOpt = opt.workers_option(
    "the grid's tasks (one at a time per worker)",
    "absent: one per core; 0: serially, in this process",
)
SchedulerOpt = opt.scheduler_option("the grid's tasks")
GridOpt = opt.option(
    list[str],
    "--grid",
    "A swept case key and its values, KEY=start:stop:step (stop included) or KEY=v1,v2,... "
    "with the dotted keys of --set and their SI units (e.g. "
    "sections.cg_offset_m=-0.05:0.10:0.05). Repeatable: the grid is the product.",
)
ResultsOpt = opt.option(Path, "--out", "Results file (netCDF); finished tasks go to OUT.parts/.")
AnalysisOpt = opt.option(
    str,
    "--analysis",
    "flutter, static or march (per grid point); --trim-lift-N, --method and --speed-tol-m-s "
    "apply to flutter and static, --seeds, --duration-s, --gust*, --disturb-twist-deg, --gains "
    "and --gain-convention to march.",
)
SweepAlphaDegOpt = opt.option(
    float | None, "--alpha-deg", "Root angle of attack [deg] (march default 1)."
)
SweepMethodOpt = opt.option(
    str | None,
    "--method",
    "flutter: uvlm (default) or pk; static: newton (default) or fixed-point.",
)
CaseCurvatureOpt = opt.option(
    bool | None,
    "--nonlinear/--linear",
    "Large-curvature bending terms or the linear beam (default: the case's structure.curvature).",
)
SeedsOpt = opt.option(str, "--seeds", "March: gust seeds, start:stop:step or a comma list.")
ReuseOpt = opt.option(bool, "--resume", "Reuse the finished tasks in OUT.parts/.")
_MAX_TABLE_ROWS = 20


def _speeds(text: str, analysis: str) -> tuple[float, ...]:
    """Speeds of ``--speeds``: a flutter sweep needs two or more, static and march one."""
    from aeroservo.aeroelastic.flutter import parse_speeds

    if analysis == "flutter" or ":" in text:
        return tuple(parse_speeds(text))
    try:
        values = [float(p) for p in text.split(",") if p.strip()]
    except ValueError:
        values = []
    if not values or not all(math.isfinite(v) and v > 0 for v in values):
        raise CaseError(f"--speeds = {text!r}: give start:stop:step or a comma list of speeds > 0")
    return tuple(values)


def _seeds(text: str) -> tuple[int, ...]:
    from aeroservo.sweeps import parse_values

    values = parse_values(text, "--seeds")
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        raise CaseError(f"--seeds = {text!r}: give integers (start:stop:step or a comma list)")
    return tuple(values)


def _analysis(analysis, speeds, alpha_deg, trim_lift_N, method, nonlinear, tol, march_options):
    from aeroservo.sweeps import ANALYSES, FlutterAnalysis, MarchAnalysis, StaticAnalysis

    if analysis not in ANALYSES:
        raise CaseError(f"--analysis = {analysis!r}: choose from {sorted(ANALYSES)}")
    values = _speeds(speeds, analysis)
    alpha_rad = None if alpha_deg is None else math.radians(alpha_deg)
    curvature = None if nonlinear is None else "nonlinear" if nonlinear else "linear"
    if analysis == "flutter":
        return FlutterAnalysis(
            speeds_m_s=values,
            method=method or "uvlm",
            alpha_rad=alpha_rad,
            trim_lift_N=trim_lift_N,
            curvature=curvature,
            speed_tol_m_s=tol,
        )
    if analysis == "static":
        return StaticAnalysis(
            speeds_m_s=values,
            alpha_rad=alpha_rad,
            trim_lift_N=trim_lift_N,
            curvature=curvature,
            method=method or "newton",
            speed_tol_m_s=tol,
        )
    if trim_lift_N is not None or method is not None:
        raise CaseError("--trim-lift-N and --method do not apply to --analysis march")
    return MarchAnalysis(
        speeds_m_s=values,
        alpha_rad=math.radians(1.0) if alpha_rad is None else alpha_rad,
        curvature=curvature,
        **march_options,
    )


def _table(result) -> None:
    from rich.console import Console
    from rich.table import Table

    rows = result.summary_rows()
    if not rows:
        return
    table = Table(title=f"{result.dataset.attrs['analysis']} sweep: {result.n_points} tasks")
    for name in rows[0]:
        if name not in ("failure_reason", "failed"):
            table.add_column(name, justify="right", overflow="fold")
    table.add_column("status", overflow="fold")
    for row in rows[:_MAX_TABLE_ROWS]:
        cells = []
        for name, value in row.items():
            if name in ("failure_reason", "failed"):
                continue
            if isinstance(value, float):
                cells.append("-" if not math.isfinite(value) else f"{value:.5g}")
            else:
                cells.append(str(value))
        cells.append(str(row["failure_reason"])[:60] or ("failed" if row["failed"] else "ok"))
        table.add_row(*cells)
    Console().print(table)
    if len(rows) > _MAX_TABLE_ROWS:
        typer.echo(f"... {len(rows) - _MAX_TABLE_ROWS} more rows in {result.out}")


@opt.case_command
def sweep(
    case: opt.CaseRef,
    grid: GridOpt,
    out: ResultsOpt,
    analysis: AnalysisOpt = "flutter",
    speeds: opt.SpeedsOpt = "40:160:5",
    alpha_deg: SweepAlphaDegOpt = None,
    trim_lift_N: opt.TrimLiftPerSpeedOpt = None,
    method: SweepMethodOpt = None,
    speed_tol_m_s: opt.SpeedTolOpt = 0.1,
    nonlinear: CaseCurvatureOpt = None,
    seeds: SeedsOpt = "0",
    duration_s: opt.MarchDurationOpt = 1.0,
    gust: opt.GustOpt = None,
    gust_amplitude_m_s: opt.GustAmplitudeOpt = 2.5,
    gust_length_m: opt.GustLengthOpt = 10.0,
    disturb_twist_deg: opt.DisturbTwistOpt = 0.5,
    gains: opt.GainsOpt = None,
    gain_convention: opt.GainConventionOpt = "si",
    workers: WorkersOpt = None,
    scheduler: SchedulerOpt = None,
    resume: ReuseOpt = False,
    *,
    as_json: bool = False,
) -> None:
    """Flutter [m/s, rad/s], static or march results at every grid point, in one netCDF."""
    from aeroservo.sweeps import run_sweep

    march_options = dict(
        seeds=_seeds(seeds),
        duration_s=duration_s,
        gust=gust,
        gust_amplitude_m_s=gust_amplitude_m_s,
        gust_length_m=gust_length_m,
        disturb_twist_rad=math.radians(disturb_twist_deg),
        gains=None if gains is None else parse_gains(gains),
        gain_convention=gain_convention,
    )
    settings = _analysis(
        analysis, speeds, alpha_deg, trim_lift_N, method, nonlinear, speed_tol_m_s, march_options
    )
    executor = executor_options(workers, scheduler, serial=False)
    kwargs = dict(out=out, executor=executor, resume=resume, overrides=list(case.overrides))
    if as_json:
        result = run_sweep(case.source, grid, settings, **kwargs)
        emit_json(result.to_json())
        return

    def started(info) -> None:
        typer.echo(f"sweep on {info.description}", err=True)
        if info.dashboard:
            typer.echo(f"dask dashboard: {info.dashboard}", err=True)

    with progress_display() as progress:
        result = run_sweep(
            case.source,
            grid,
            settings,
            progress=stage_callback(progress, "grid points"),
            on_start=started,
            **kwargs,
        )
    _table(result)
    typer.echo(
        f"{result.n_points} tasks: {result.n_computed} computed, {result.n_reused} reused, "
        f"{result.n_failed} failed; wrote {result.out} ({result.seconds:.1f} s, {result.executor})"
    )
