"""``aeroservo flutter``: flutter and divergence speeds from a speed sweep."""

from __future__ import annotations

import math
from pathlib import Path

import typer

from aeroservo.cli import options as opt
from aeroservo.cli.common import check_alpha_or_trim, emit_json, executor_options
from aeroservo.errors import ArgumentError, CaseError
from aeroservo.fileio import atomic_write
from aeroservo.progress import progress_display, stage_callback

__all__ = ["flutter"]

FlutterWorkersOpt = opt.workers_option(
    "the speeds (and each bisection round)", "0 or absent: serially, in this process"
)
FlutterSchedulerOpt = opt.scheduler_option("the speeds")
FlutterMethodOpt = opt.option(str, "--method", "uvlm (linearised vortex lattice) or pk (strip).")
PlotsOutOpt = opt.option(
    Path | None, "--out", "Folder for the V-g / V-omega PNGs and the table (JSON)."
)
ConvergeOpt = opt.option(
    bool,
    "--converge",
    "Sweep on 2-3 lattices refined 2x chordwise (the step follows) and report each flutter "
    "speed [m/s], the one-order fit (observed order, Richardson value) and the known-order "
    "extrapolation (--orders) with its estimated error [m/s]; the case's lattice's error [%] "
    "against both. The 1 % bar uses the known-order value: one fitted power folds the levels' "
    "two terms (the rate's O(dt) lag, the lattice's O(h^2)) into an apparent order that biases "
    "its limit.",
)
OrdersOpt = opt.option(
    str | None,
    "--orders",
    "Known error orders of --converge's extrapolation, increasing, e.g. 1,2 [-]; default 1,2 "
    "under aero.circulation_rate = backward (its O(dt) lag, the step following the lattice, "
    "and the lattice's O(h^2)), 2,3 under bdf2.",
)
LevelsOpt = opt.option(int, "--levels", "Lattices of --converge (2 or 3) [-].")
RefineSpanOpt = opt.option(bool, "--refine-span", "--converge also refines the strips 2x.")
LoopControllerOpt = opt.option(
    Path | None,
    "--controller",
    "Also sweep with this controller in the loop (aeroservo-controller JSON): closed-loop "
    "flutter speed [m/s] and frequency [rad/s] under 'closed_loop'.",
)


def _executor(workers, scheduler, method):
    """The sweep's ExecutorOptions (serial when neither option is given), as ArgumentErrors."""
    try:
        options = executor_options(workers, scheduler)
    except CaseError as exc:
        raise ArgumentError(str(exc)) from None
    if method == "pk" and not options.serial:
        raise ArgumentError(
            "--workers/--scheduler: the p-k sweep is one call in this process; use them "
            "with --method uvlm"
        )
    return options


@opt.case_command
def flutter(
    case: opt.CaseRef,
    speeds: opt.SpeedsOpt = "40:160:5",
    alpha_deg: opt.FixedAlphaDegOpt = None,
    trim_lift_N: opt.TrimLiftPerSpeedOpt = None,
    method: FlutterMethodOpt = "uvlm",
    speed_tol_m_s: opt.SpeedTolOpt = 0.1,
    out: PlotsOutOpt = None,
    converge: ConvergeOpt = False,
    orders: OrdersOpt = None,
    levels: LevelsOpt = 3,
    refine_span: RefineSpanOpt = False,
    controller_file: LoopControllerOpt = None,
    workers: FlutterWorkersOpt = None,
    scheduler: FlutterSchedulerOpt = None,
    *,
    as_json: bool = False,
) -> None:
    """Flutter speed [m/s] and frequency [rad/s], divergence speed [m/s], V-g table.

    With --controller the sweep is repeated with the controller in the loop (full-order
    linear models, the loop closed as the march applies it) and the V-g / V-omega of both
    are drawn on one figure (flutter_open_closed.png in --out). With --workers N or
    --scheduler ADDRESS the speeds run in parallel on dask (one cluster for every sweep of
    the command); the results equal the serial ones.
    """
    from aeroservo.aeroelastic.flutter import FLUTTER_METHODS, flutter_sweep, parse_speeds
    from aeroservo.figures.flutter import plot_flutter

    if method not in FLUTTER_METHODS:
        raise ArgumentError(f"--method = {method!r}: choose from {list(FLUTTER_METHODS)}")
    check_alpha_or_trim(alpha_deg, trim_lift_N)
    if method == "uvlm" and alpha_deg is None and trim_lift_N is None:
        raise ArgumentError("--alpha-deg or --trim-lift-N is required with --method uvlm")
    values = parse_speeds(speeds)
    if not (math.isfinite(speed_tol_m_s) and speed_tol_m_s > 0):
        raise ArgumentError(f"--speed-tol-m-s = {speed_tol_m_s!r}: must be > 0 [m/s]")
    options = _executor(workers, scheduler, method)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    wing = case.load()
    if converge:
        if method != "uvlm":
            raise ArgumentError("--converge refines the vortex lattice: use it with --method uvlm")
        with options.session() as session:
            known = _parse_orders(orders, levels)
            _converge(
                wing, values, alpha_deg, trim_lift_N, levels, refine_span, known, as_json, session
            )
        return
    law = None
    if controller_file is not None:
        from aeroservo.config import case_to_toml
        from aeroservo.controllers import load_controller

        if method != "uvlm":
            raise ArgumentError(
                "--controller needs --method uvlm (the closed loop of the UVLM models)"
            )
        law = load_controller(controller_file, case=case_to_toml(wing))
    kwargs = dict(
        alpha_rad=None if alpha_deg is None else math.radians(alpha_deg),
        trim_lift_N=trim_lift_N,
        method=method,
        speed_tol_m_s=speed_tol_m_s,
    )
    with options.session() as session, progress_display(json_output=as_json) as progress:
        if method == "uvlm":
            kwargs["executor"] = session
        # the p-k sweep is one fast call: no progress calls
        per_speed = None if method == "pk" else stage_callback(progress, "speeds")
        result = flutter_sweep(wing, values, progress=per_speed, **kwargs)
        closed = None
        if law is not None:
            per_speed = stage_callback(progress, "closed-loop speeds")
            closed = flutter_sweep(wing, values, controller=law, progress=per_speed, **kwargs)
    payload = result.to_json()
    payload["case"] = wing.name
    payload["executor"] = session.info.description
    kernels = _wake_kernels(wing, values) if method == "uvlm" else []
    if any(k["wake_kernel"] != "exact" for k in kernels):
        # only when the treecode ran (absent: the exact kernel at every speed, the JSON of
        # FlutterResult.to_json() plus case and executor, as before)
        payload["wake_kernel"] = kernels
    if closed is not None:
        payload["closed_loop"] = closed.to_json()
    if out is not None:
        import json

        paths = plot_flutter(result, out)
        if closed is not None:
            from aeroservo.figures import plot_flutter_open_closed

            paths.append(plot_flutter_open_closed(result, closed, out / "flutter_open_closed.png"))
        payload["plots"] = [str(p) for p in paths]
        text = json.dumps(payload, indent=1)
        atomic_write(out / "flutter.json", lambda tmp: tmp.write_text(text))
    if as_json:
        emit_json(payload)
        return

    def fmt(v, unit):
        return "none in range" if v is None else f"{v:.2f} {unit}"

    where = "" if options.serial else f", {session.info.description}"
    typer.echo(
        f"{wing.name} ({method}): flutter {fmt(result.flutter_speed_m_s, 'm/s')} at "
        f"{fmt(result.flutter_frequency_rad_s, 'rad/s')}; divergence "
        f"{fmt(result.divergence_speed_m_s, 'm/s')} ({result.seconds:.1f} s{where})"
    )
    if closed is not None:
        typer.echo(
            f"closed loop ({controller_file.name}): flutter "
            f"{fmt(closed.flutter_speed_m_s, 'm/s')} at "
            f"{fmt(closed.flutter_frequency_rad_s, 'rad/s')} ({closed.seconds:.1f} s)"
        )
    if out is not None:
        typer.echo(f"wrote {', '.join(payload['plots'])}")


_ORDERS_FROM = {"backward": "backward dGamma/dt", "bdf2": "bdf2 dGamma/dt", "given": "--orders"}


def _parse_orders(text, levels):
    """``--orders`` as a tuple of floats (None: the case's default)."""
    if text is None:
        return None
    try:
        values = tuple(float(part) for part in text.split(","))
    except ValueError:
        values = ()
    if (
        len(values) < levels - 1
        or not all(math.isfinite(p) and p > 0 for p in values)
        or any(b <= a for a, b in zip(values, values[1:], strict=False))
    ):
        raise ArgumentError(
            f"--orders = {text!r}: give {max(levels - 1, 1)} positive increasing orders "
            "(one fewer than --levels), e.g. 1,2"
        )
    return values


def _wake_kernels(wing, speeds) -> list[dict]:
    """The wake's kernel at each speed (``--json``: exact, or the treecode and its angle)."""
    from aeroservo.coupled.system import wake_kernel_for_case

    return [{"speed_m_s": float(v), **wake_kernel_for_case(wing, float(v))} for v in speeds]


def _level_kernel(wing, level, speeds) -> dict:
    """The wake's kernel of one ``--converge`` level at its flutter speed (or first speed)."""
    from aeroservo.config import with_overrides
    from aeroservo.coupled.system import wake_kernel_for_case

    case = with_overrides(
        wing, [f"discretisation.n_chord={level.n_chord}", f"discretisation.n_span={level.n_span}"]
    )
    v = level.flutter_speed_m_s if level.flutter_speed_m_s is not None else float(speeds[0])
    return {"n_chord": level.n_chord, "n_span": level.n_span, "speed_m_s": float(v)} | (
        wake_kernel_for_case(case, float(v))
    )


def _converge(wing, values, alpha_deg, trim_lift_N, levels, refine_span, known, as_json, session):
    from aeroservo.aeroelastic.convergence import flutter_convergence

    with progress_display(json_output=as_json) as progress:

        def show(k, n, level):
            progress("lattices", k + 1, n)  # k: the index of the level just finished
            if not as_json:
                v = level.flutter_speed_m_s
                typer.echo(
                    f"  {level.n_chord} x {level.n_span} panels: flutter "
                    f"{'none' if v is None else f'{v:.2f} m/s'} ({level.seconds:.0f} s)",
                    err=True,
                )

        progress("lattices", 0, levels)
        result = flutter_convergence(
            wing,
            values,
            alpha_rad=None if alpha_deg is None else math.radians(alpha_deg),
            trim_lift_N=trim_lift_N,
            n_levels=levels,
            refine_span=refine_span,
            known_orders=known,
            progress=show,
            executor=session,  # passed on to each level's flutter_sweep
        )
    payload = result.to_json()
    payload["case"] = wing.name
    if as_json:
        payload["wake_kernel"] = [_level_kernel(wing, lv, values) for lv in result.levels]
        emit_json(payload)
        return
    for line in _convergence_lines(result):
        typer.echo(line)


def _convergence_lines(result) -> list[str]:
    """The printed table of a ``ConvergenceResult``: levels, both extrapolations, the bar."""
    from aeroservo.aeroelastic.convergence import BAR_REL

    v_known = result.known_order_speed_m_s
    lines = []
    for lv in result.levels:
        v = lv.flutter_speed_m_s
        rel = "" if v is None or v_known is None else f"  {100 * (v / v_known - 1):+6.2f} %"
        lines.append(
            f"{lv.n_chord:4d} x {lv.n_span:<4d} flutter "
            + ("none" if v is None else f"{v:8.2f} m/s")
            + rel
        )
    if v_known is not None:
        lines[0] += " vs the known-order value"
    order = result.observed_order
    line = "one-order fit: observed order " + ("n/a" if order is None else f"{order:.2f}")
    if result.extrapolated_speed_m_s is not None:
        line += (
            f"; Richardson {result.extrapolated_speed_m_s:.2f} m/s (estimated error of the "
            f"finest lattice {result.error_estimate_m_s:.2f} m/s); coarsest lattice "
            f"{100 * result.coarsest_error_one_order_rel:+.2f} %"
        )
    lines.append(line)
    if v_known is not None:
        orders = ", ".join(f"{p:g}" for p in result.known_orders)
        coarse = result.levels[0]
        lines.append(
            f"known orders {orders} ({_ORDERS_FROM.get(result.orders_source, 'given')}): "
            f"{v_known:.2f} +- "
            f"{result.known_order_error_m_s:.2f} m/s; coarsest lattice "
            f"{100 * result.coarsest_error_rel:+.2f} %"
        )
        lines.append(
            f"{100 * BAR_REL:g} % bar: {coarse.n_chord} x {coarse.n_span} "
            f"{'within' if result.meets_bar else 'outside'} "
            f"({100 * result.coarsest_error_rel:+.2f} % +- "
            f"{100 * result.known_order_error_m_s / v_known:.2f} %), judged against the "
            f"known-order value ({result.bar_reason})"
        )
    if result.note:
        lines.append(f"note: {result.note}")
    return lines
