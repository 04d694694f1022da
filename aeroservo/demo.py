"""The demo: the whole chain on the built-in thesis wing, end to end, as one workflow.

:func:`run_demo` runs, in order (each a function with its result):

1. structure: the modal model's natural frequencies (:func:`aeroservo.structure.build_modal_model`);
2. statics (:func:`demo_statics`): the aeroelastic equilibrium at 50 m/s, linear and
   nonlinear curvature, at 3.5 and 5.9 deg;
3. open-loop flutter (:func:`demo_open_loop`): the strip-theory p-k estimate and the linear
   UVLM models swept in speed at the lift of 50 m/s and 5.9 deg (thesis 5.3);
4. design, 5. verification, 6. report, per law (:func:`demo_chains`): the thesis's two-gain
   structure (``velocity-multipoint``) and the speed-banded LQG (``lqg-accelerometers``),
   demo-sized (4 design speeds, 2 starts), each designed, certified on the full-order
   models, flown in the nonlinear march and reported (:func:`aeroservo.verify.clear_controller`),
   as two dask tasks (one per core) or in process.

It returns a :class:`DemoResult`; its ``summary`` is what ``aeroservo demo --json`` prints and
``summary.json`` holds. The library prints nothing: ``aeroservo demo`` parses, calls, prints.
It sits above ``verify``, ``sweeps``, ``figures`` and ``recording`` (its own layer).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path

import numpy as np

from aeroservo.errors import CaseError
from aeroservo.progress import ProgressCallback, notify, stage_callback

__all__ = [
    "DEMO_DESIGN_SPEEDS",
    "DEMO_STARTS",
    "FLUTTER_SWEEP_RATIOS",
    "LOCUS_SCALES",
    "ChainTask",
    "DemoResult",
    "demo_chains",
    "demo_open_loop",
    "demo_spec",
    "demo_statics",
    "run_chain",
    "run_demo",
]

#: Speeds of the demo's linear flutter sweep, x the wing's strip-theory p-k flutter speed
#: (10 speeds, 0.66 to 1.85 x: 50 to 140 m/s on the thesis wing's 75.8 m/s), rounded to
#: 0.1 m/s; the boundary is bisected to 0.1 m/s.
FLUTTER_SWEEP_RATIOS = tuple(float(r) for r in np.linspace(0.66, 1.85, 10))
#: Design speeds and starts of the demo's designs (the presets use 8 speeds, 10 starts).
DEMO_DESIGN_SPEEDS, DEMO_STARTS = 4, 2
#: Gain scales of the designed loops' root loci in the reports.
LOCUS_SCALES = (0.0, 0.5, 1.0, 1.5)
#: The demo's laws: spec preset -> the summary's key.
_LAWS = {"velocity-multipoint": "velocity", "lqg-accelerometers": "lqg"}


def demo_statics(case) -> list[dict]:
    """Step 2: the static equilibria at 50 m/s and 3.5, 5.9 deg, linear and nonlinear
    curvature.

    Parameters
    ----------
    case : WingCase

    Returns
    -------
    list of dict
        Per angle: ``alpha_deg``, per curvature ``tip_bending_pct`` [% semi-span],
        ``tip_twist_deg``, ``CL``, and ``<curvature>_lift_N`` [N].

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.demo import demo_statics
    >>> rows = demo_statics(load_case("luton1991", ["discretisation.n_span=8",
    ...                                             "discretisation.n_chord=2"]))
    >>> [row["alpha_deg"] for row in rows], rows[1]["linear_lift_N"] > rows[0]["linear_lift_N"]
    ([3.5, 5.9], True)
    """
    from aeroservo.coupled import AeroelasticSystem, solve_static

    statics = []
    for alpha_deg in (3.5, 5.9):
        row = {"alpha_deg": alpha_deg}
        for curvature in ("linear", "nonlinear"):
            system = AeroelasticSystem(
                case, speed_m_s=50.0, alpha_rad=math.radians(alpha_deg), curvature=curvature
            )
            sol = solve_static(system)
            row[curvature] = {
                "tip_bending_pct": sol.tip_bending_pct(case.geometry.semispan_m),
                "tip_twist_deg": math.degrees(sol.tip_twist_rad),
                "CL": sol.CL,
            }
            row[f"{curvature}_lift_N"] = sol.lift_N
        statics.append(row)
    return statics


def demo_open_loop(case, trim_lift_N: float, out_dir, *, progress=None):
    """Step 3: the strip-theory p-k estimate and the linear UVLM sweep at constant lift,
    with its V-g / V-omega figures.

    Parameters
    ----------
    case : WingCase
    trim_lift_N : float
        The lift every speed is trimmed to [N].
    out_dir : path-like
        Where the figures go (``flutter*.png``).
    progress : ProgressCallback, optional
        ``progress("open-loop flutter", done, n_speeds)``.

    Returns
    -------
    part : dict
        ``pk``, ``uvlm_linear`` (flutter and divergence speeds [m/s], flutter frequency
        [rad/s]) and ``flutter_figures``.
    sweep : FlutterResult

    Examples
    --------
    >>> part, sweep = demo_open_loop(case, 7819.0, "demo_out")  # doctest: +SKIP

    (Ten linearisations: run by tests/cli/test_demo.py.)
    """
    from aeroservo.aeroelastic.flutter import flutter_sweep
    from aeroservo.figures.flutter import plot_flutter
    from aeroservo.workflows.envelope import wing_estimate

    pk = wing_estimate(case)
    part: dict = {
        "pk": {
            "flutter_speed_m_s": pk.pk_flutter_speed_m_s,
            "flutter_frequency_rad_s": pk.pk_flutter_frequency_rad_s,
            "divergence_speed_m_s": pk.pk_divergence_speed_m_s,
        },
        "lattice_divergence_speed_m_s": pk.divergence_speed_m_s,
    }
    if pk.pk_flutter_speed_m_s is None:
        raise CaseError(
            f"open-loop flutter: {pk.describe()}: the demo's sweep is relative to the p-k "
            "flutter speed"
        )
    speeds = [round(r * pk.pk_flutter_speed_m_s, 1) for r in FLUTTER_SWEEP_RATIOS]
    notify(progress, "open-loop flutter", 0, len(speeds))
    sweep = flutter_sweep(
        case,
        speeds,
        trim_lift_N=trim_lift_N,
        alpha_rad=math.radians(5.9),
        progress=stage_callback(progress, "open-loop flutter"),
    )
    part["uvlm_linear"] = {
        "trim_lift_N": trim_lift_N,
        "flutter_speed_m_s": sweep.flutter_speed_m_s,
        "flutter_frequency_rad_s": sweep.flutter_frequency_rad_s,
        "divergence_speed_m_s": sweep.divergence_speed_m_s,
    }
    part["flutter_figures"] = [str(p) for p in plot_flutter([sweep], Path(out_dir), stem="flutter")]
    return part, sweep


def demo_spec(name: str, flutter: dict):
    """A spec preset sized for the demo (4 design speeds, 2 starts), with the open-loop
    flutter point of step 3.

    Parameters
    ----------
    name : str
        Spec preset.
    flutter : dict
        ``flutter_speed_m_s`` [m/s] and ``flutter_frequency_rad_s`` [rad/s].

    Returns
    -------
    DesignSpec

    Examples
    --------
    >>> from aeroservo.demo import demo_spec
    >>> spec = demo_spec("velocity-multipoint",
    ...                  {"flutter_speed_m_s": 92.0, "flutter_frequency_rad_s": 19.2})
    >>> spec.speeds.count, spec.objective.n_starts, spec.speeds.open_loop_flutter_m_s
    (4, 2, 92.0)
    """
    from aeroservo.design.spec import FixedStructureSpec, load_spec

    spec = load_spec(name)
    speeds = spec.speeds.model_copy(
        update={
            "count": DEMO_DESIGN_SPEEDS,
            "open_loop_flutter_m_s": flutter["flutter_speed_m_s"],
            "open_loop_flutter_frequency_rad_s": flutter["flutter_frequency_rad_s"],
        }
    )
    update = {"speeds": speeds}
    if isinstance(spec, FixedStructureSpec):  # an LQG has no starts
        update["objective"] = spec.objective.model_copy(update={"n_starts": DEMO_STARTS})
    return spec.model_copy(update=update)


@dataclasses.dataclass(frozen=True)
class ChainTask:
    """One law's clearance chain (steps 4-6), a pure task for a dask worker.

    Attributes
    ----------
    name : str
        Spec preset.
    out_dir : str
        The law's folder.
    flutter : dict
        The open-loop flutter point (``demo_spec``).
    sweep : FlutterResult
        The open-loop sweep (the report's figure).
    verify_speeds_m_s : tuple of float or None
        Kick runs [m/s]; None: the spec's verification speeds at the wing's flutter speed.
    gusts : tuple of GustCase
    duration_s : float
        Length of each kick run [s].
    """

    name: str
    out_dir: str
    flutter: dict
    sweep: object
    verify_speeds_m_s: tuple
    gusts: tuple
    duration_s: float


def run_chain(task: ChainTask) -> dict:
    """Design, certify, verify and report one preset (runs in a worker or in process);
    its runs are recorded to ``<out_dir>/runs.rrd``.

    Parameters
    ----------
    task : ChainTask

    Returns
    -------
    dict
        The JSON-able part of the summary: files, ``design``, ``verification``, ``gusts``
        (per gust case, open vs closed loop RMS and their ratios), ``seconds``.

    Examples
    --------
    >>> part = run_chain(task)  # doctest: +SKIP

    (A design and its marches: run by tests/cli/test_demo.py.)
    """
    from aeroservo.config import load_case
    from aeroservo.recording import RunRecorder
    from aeroservo.verify.clearance import clear_controller

    case = load_case("luton1991")
    out = Path(task.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    with RunRecorder(str(out / "runs.rrd"), spawn=False) as recorder:
        result = clear_controller(
            case,
            demo_spec(task.name, task.flutter),
            out,
            verify_speeds_m_s=task.verify_speeds_m_s,
            gusts=task.gusts,
            duration_s=task.duration_s,
            open_loop_runs=False,
            open_loop_flutter=task.sweep,
            recorder=recorder,
            root_locus_scales=LOCUS_SCALES,
        )
    return {
        "name": task.name,
        "controller_file": str(result.controller_file),
        "report_html": str(result.report.html),
        "rerun": str(out / "runs.rrd"),
        "design": result.design.to_json(),
        "verification": result.verification.to_json(),
        "gusts": result.verification.gust_rms_json(),
        "seconds": result.seconds,
    }


def _chain_tasks(out_dir: Path, flutter: dict, sweep, duration_s: float) -> list[ChainTask]:
    from aeroservo.verify import GustCase

    v_gust = round(0.8 * flutter["flutter_speed_m_s"], 1)
    gust = GustCase(
        speed_m_s=v_gust,
        intensity_m_s=1.0,
        length_m=100.0,
        seed=1,
        # the field's correlation time is L/V ~ 1.5 s: three march durations (3 s by
        # default) so that the RMS covers a couple of them
        duration_s=max(3.0 * duration_s, 1.0),
        min_rbm_rms_reduction=0.2,
        max_tip_twist_rms_ratio=1.0,
    )
    return [
        ChainTask(
            "velocity-multipoint",
            str(out_dir / "velocity"),
            flutter,
            sweep,
            None,
            (),
            duration_s,
        ),
        ChainTask(
            "lqg-accelerometers",
            str(out_dir / "lqg"),
            flutter,
            sweep,
            (v_gust,),
            (gust,),
            duration_s,
        ),
    ]


def demo_chains(
    out_dir, flutter: dict, sweep, duration_s: float, workers: int | None = None, *, progress=None
) -> dict:
    """Steps 4-6 for both laws, as two dask tasks (one per core) or in process.

    Parameters
    ----------
    out_dir : path-like
        The demo's folder (the laws go to ``velocity/`` and ``lqg/``).
    flutter : dict
        The open-loop flutter point (``uvlm_linear`` of :func:`demo_open_loop`).
    sweep : FlutterResult
    duration_s : float
        Length of each kick run [s]; the gust run is 3 x as long (at least 1 s).
    workers : int, optional
        Processes (None: one per core, at most 2; 0 or 1: in this process).
    progress : ProgressCallback, optional
        ``progress("laws", done, 2)`` as each law's chain ends.

    Returns
    -------
    dict
        ``{"velocity": part, "lqg": part}`` (:func:`run_chain`'s parts).

    Examples
    --------
    >>> parts = demo_chains("demo_out", flutter, sweep, 1.0)  # doctest: +SKIP

    (Two designs and their marches: run by tests/cli/test_demo.py.)
    """
    from aeroservo.sweeps import ExecutorOptions, available_cores, run_tasks

    tasks = _chain_tasks(Path(out_dir), flutter, sweep, duration_s)
    n = min(2, available_cores() if workers is None else workers)
    options = ExecutorOptions(workers=n if n >= 2 else 0, dashboard=False)
    parts: dict = {}
    notify(progress, "laws", 0, len(tasks))

    def done(part):
        parts[part["name"]] = part
        notify(progress, "laws", len(parts), len(tasks))

    run_tasks(run_chain, tasks, options, on_result=done)
    return {_LAWS[task.name]: parts[task.name] for task in tasks}


@dataclasses.dataclass(frozen=True, eq=False)
class DemoResult:
    """Outcome of :func:`run_demo`.

    Attributes
    ----------
    out_dir : Path
    summary : dict
        What ``summary.json`` holds (JSON-able; ``aeroservo demo --json`` prints it).
    case : WingCase
    statics : list of dict
        :func:`demo_statics`.
    open_loop_sweep : FlutterResult
    gust_speed_m_s : float or None
        The LQG's verification and gust speed, 0.8 x the open-loop flutter speed [m/s].
    seconds : float
        Wall time [s].
    """

    out_dir: Path
    summary: dict
    case: object
    statics: list
    open_loop_sweep: object
    gust_speed_m_s: float | None
    seconds: float

    @property
    def verify_speeds_m_s(self) -> tuple:
        """The two-gain law's kick speeds [m/s]: its spec's verification speeds at the wing's
        flutter speed (empty when no flutter speed was found).

        Examples
        --------
        >>> from aeroservo.demo import DemoResult
        >>> summary = {"velocity": {"design": {"verification_speeds_m_s": [99.9, 125.0]}}}
        >>> DemoResult(".", summary, None, [], None, None, 0.0).verify_speeds_m_s
        (99.9, 125.0)
        """
        part = self.summary.get("velocity")
        if not part:
            return ()
        return tuple(part["design"]["verification_speeds_m_s"])

    @property
    def laws(self) -> dict:
        """``{"velocity": part, "lqg": part}``; empty when no flutter speed was found.

        Examples
        --------
        >>> from aeroservo.demo import DemoResult
        >>> DemoResult(".", {"case": "luton1991"}, None, [], None, None, 0.0).laws
        {}
        """
        return {k: self.summary[k] for k in _LAWS.values() if k in self.summary}


def run_demo(
    out_dir,
    duration_s: float = 1.0,
    workers: int | None = None,
    *,
    progress: ProgressCallback | None = None,
) -> DemoResult:
    """Run the demo (the module notes); results and ``summary.json`` under ``out_dir``.

    Parameters
    ----------
    out_dir : path-like
        Created if missing.
    duration_s : float
        Length of each kick run [s].
    workers : int, optional
        Processes for the two laws' chains (None: one per core, at most 2; 0 or 1: in
        this process, one after the other).
    progress : ProgressCallback, optional
        ``progress(stage, done, total)``: ``"structure"``, ``"statics"``,
        ``"open-loop flutter"`` (speeds), ``"laws"``.

    Returns
    -------
    DemoResult
        Without the laws (``laws`` empty) when the sweep finds no flutter speed.

    Examples
    --------
    >>> import aeroservo as asv
    >>> result = asv.run_demo("demo_out")  # doctest: +SKIP
    >>> result.summary["uvlm_linear"]["flutter_speed_m_s"]  # doctest: +SKIP
    92.4

    (About 5 minutes on 2 cores: run by tests/cli/test_demo.py through ``aeroservo demo``.)
    """
    from aeroservo.config import load_case
    from aeroservo.fileio import atomic_write
    from aeroservo.structure import build_modal_model

    t0 = time.perf_counter()
    out = Path(out_dir).resolve()
    out.mkdir(parents=True, exist_ok=True)
    case = load_case("luton1991")
    summary: dict = {"case": case.name, "out": str(out)}
    notify(progress, "structure", 0, 1)
    summary["modes_rad_s"] = build_modal_model(case).natural_frequencies_rad_s.tolist()
    notify(progress, "structure", 1, 1)
    notify(progress, "statics", 0, 1)
    statics = demo_statics(case)
    notify(progress, "statics", 1, 1)
    summary["static_50_m_s"] = statics
    # Thesis 5.3: the angle falls with speed to keep the lift of 50 m/s at 5.9 deg.
    part, sweep = demo_open_loop(case, statics[-1]["linear_lift_N"], out, progress=progress)
    summary |= part
    flutter = part["uvlm_linear"]
    v_gust = None
    if flutter["flutter_speed_m_s"] is not None:
        v_gust = round(0.8 * flutter["flutter_speed_m_s"], 1)
        summary |= demo_chains(out, flutter, sweep, duration_s, workers, progress=progress)
        summary["seconds"] = time.perf_counter() - t0
        text = json.dumps(summary, indent=2)
        atomic_write(out / "summary.json", lambda tmp: tmp.write_text(text))
    seconds = time.perf_counter() - t0
    return DemoResult(out, summary, case, statics, sweep, v_gust, seconds)
