"""Design, certify, verify and report in one call: a controller's clearance.

``clear_controller(case, spec)`` is the chain a control engineer runs for one law:

1. :func:`aeroservo.workflows.design.design_controller` — the law designed on reduced
   plants, certified on the full-order ones (damping, spectral radius, margins, disk
   margins) and its closed-loop flutter speed from full-order linear models;
2. the controller file (JSON, with the case's stamp and the design's numbers);
3. :func:`aeroservo.verify.verify_controller` — the law flown in the nonlinear march at the
   spec's verification speeds (kick runs, open loop beside closed loop) and in the gust
   cases given, with the actuator limits active, beside the linear closed loop;
4. the report (:func:`aeroservo.report.write_report`): HTML with the figures embedded and its
   JSON twin, the design's requirements first, then the verification's.

Speeds at or past the closed-loop flutter speed need not decay (only the agreement with
the linear prediction is checked there).
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

__all__ = ["ClearanceResult", "clear_controller"]


@dataclasses.dataclass(frozen=True, eq=False)
class ClearanceResult:
    """Outcome of :func:`clear_controller`.

    Attributes
    ----------
    design : DesignResult
    verification : VerificationResult
    controller_file : Path
    report : ReportFiles
        ``html``, ``json`` (and ``screenshot``) paths.
    seconds : dict
        Wall times: ``design_s``, ``verify_s``, ``report_s`` [s].
    """

    design: object
    verification: object
    controller_file: Path
    report: object
    seconds: dict

    @property
    def all_passed(self) -> bool:
        """Every design requirement met and every verification run passed."""
        return all(r["passed"] for r in self.design.requirements) and bool(
            self.verification.all_passed
        )

    def to_json(self) -> dict:
        return {
            "design": self.design.to_json(),
            "verification": self.verification.to_json(),
            "controller_file": str(self.controller_file),
            "report_html": str(self.report.html),
            "report_json": str(self.report.json),
            "all_passed": self.all_passed,
            "seconds": self.seconds,
        }


def clear_controller(
    case,
    spec,
    out_dir,
    *,
    verify_speeds_m_s=None,
    gusts=(),
    duration_s: float = 1.5,
    open_loop_runs: bool = True,
    root_locus_scales=(0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5),
    executor=None,
    open_loop_flutter=None,
    linear_models=None,
    recorder=None,
    screenshot: bool = False,
    progress=None,
):
    """Design ``spec`` for ``case``, verify it in the nonlinear march, write the report.

    Parameters
    ----------
    case : WingCase or str
    spec : DesignSpec or str
        Spec or preset name.
    out_dir : path-like
        Folder (created): ``controller.json``, the runs' netCDF files, ``report.html``,
        ``report.json``.
    verify_speeds_m_s : sequence of float, optional
        Default: the spec's verification speeds at the wing's own flutter speed, cut at the
        divergence-bounded limit (``DesignResult.verification_speeds_m_s``).
    gusts : sequence of GustCase
        Gust runs (open and closed loop in the same seeded field).
    duration_s : float
        Length of each kick run [s].
    open_loop_runs : bool
        Also march each kick run open loop.
    root_locus_scales : sequence of float or None
        Scales of the designed gain for the root locus of the loop at each verification
        speed (full-order models); None: no locus.
    executor : ExecutorOptions, optional
        Run the verification marches on dask.distributed workers (default: serial).
    open_loop_flutter : FlutterResult, optional
        The open-loop sweep, for the report's V-g / V-omega figure.
    linear_models : dict, optional
        ``{speed: LinearModel}`` shared with other designs (filled).
    recorder : RunRecorder, optional
        Open Rerun recorder for the runs.
    screenshot : bool
        Also write the report's first-screen screenshot (headless Chromium).
    progress : callable, optional
        ``progress(message)`` at each stage.

    Returns
    -------
    ClearanceResult

    Examples
    --------
    A design, its verification marches and the report (minutes); ``tests/cli/test_demo.py``
    runs it through ``aeroservo demo``:

    >>> from aeroservo.config import load_case
    >>> from aeroservo.design import load_spec
    >>> case = load_case("luton1991")
    >>> spec = load_spec("velocity-multipoint")
    >>> result = clear_controller(case, spec, "clearance")  # doctest: +SKIP
    >>> result.all_passed  # doctest: +SKIP
    True
    """
    from aeroservo.config import case_to_toml, load_case
    from aeroservo.controllers import save_controller
    from aeroservo.report import write_report
    from aeroservo.verify.report import design_sections, verification_report
    from aeroservo.verify.runs import verify_controller
    from aeroservo.workflows.design import design_controller

    say = progress or (lambda message: None)
    if isinstance(case, str):
        case = load_case(case)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    seconds = {}
    t0 = time.perf_counter()
    design = design_controller(
        case,
        spec,
        progress=lambda stage, done, total: say(f"design: {stage} {done}/{total}"),
        linear_models=linear_models,
    )
    seconds["design_s"] = time.perf_counter() - t0
    controller_file = save_controller(
        out / "controller.json", design.law, case=case_to_toml(case), design=design.file_record()
    )
    speeds = (
        list(design.verification_speeds_m_s)
        if verify_speeds_m_s is None
        else [float(v) for v in verify_speeds_m_s]
    )
    trim = design.spec.trim
    t1 = time.perf_counter()
    verification = verify_controller(
        case,
        design.law,
        speeds_m_s=speeds,
        trim_lift_N=trim.lift_N,
        alpha_rad=None if trim.alpha_deg is None else math.radians(trim.alpha_deg),
        duration_s=duration_s,
        gusts=tuple(gusts),
        open_loop=open_loop_runs,
        require_decay_m_s=design.closed_loop_flutter_speed_m_s,
        root_locus_scales=root_locus_scales,
        executor=executor,
        out_dir=out,
        recorder=recorder,
        progress=lambda name, k, n: say(f"verify {k}/{n}: {name}"),
    )
    seconds["verify_s"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    sections = design_sections(design)
    sections["extra_requirements"] = tuple(sections.get("extra_requirements", ())) + tuple(
        _authority_rows(case, design, gusts)
    )
    report = verification_report(
        verification,
        controller=design.law,
        open_loop_flutter=open_loop_flutter,
        closed_loop_flutter=design.closed_loop_sweep,
        title=f"{case.name}: {design.spec.name} ({design.spec.structure}) clearance",
        stage_seconds={f"design: {k}": v for k, v in design.seconds.items()},
        notes=tuple(design.envelope_notes),
        **sections,
    )
    if report.controller is not None:  # the report links the controller file beside it
        report = dataclasses.replace(
            report,
            controller=dataclasses.replace(report.controller, file_name=Path(controller_file).name),
        )
    files = write_report(report, out, screenshot=screenshot)
    seconds["report_s"] = time.perf_counter() - t2
    say(f"report {files.html}")
    return ClearanceResult(
        design=design,
        verification=verification,
        controller_file=Path(controller_file),
        report=files,
        seconds=seconds,
    )


def _authority_rows(case, design, gusts) -> list:
    """Per gust case with a root-bending-moment requirement: the tip twist that a steady
    cut of that size costs with this aileron (static gains of the linear model at the gust
    speed, :mod:`aeroservo.design.authority`) -- a limit of the surface, beside the march's
    RMS requirements; on a wing with several surfaces also the cut their twist-neutral
    combination makes within the limits at the 107 m design gust."""
    from aeroservo.design.authority import quasi_static_authority

    rows = []
    for g in gusts:
        if g.min_rbm_rms_reduction is None:
            continue
        auth = design.authority_at(g.speed_m_s, rtol=1e-6)
        tol = 1e-6 * g.speed_m_s
        kept = getattr(design, "surface_authority", None) or []
        several = next((a for a in kept if abs(a.speed_m_s - g.speed_m_s) <= tol), None)
        if auth is None or (several is None and len(case.surfaces) > 1):
            model = _gust_model(design, case, g.speed_m_s)
            if several is None and len(case.surfaces) > 1:
                several = _surface_authority(case, model.system, g.speed_m_s)
            auth = auth or quasi_static_authority(_selected(model, design, case), g.speed_m_s)
        rows.append(_twist_row(g, auth))
        if several is not None and len(several.surfaces) > 1:
            rows.append(_surfaces_row(g, several))
    return rows


def _gust_model(design, case, speed_m_s: float):
    """The linear model of every surface at a gust speed that is no design speed."""
    from aeroservo.linear.linearize import linearize

    trim = design.spec.trim
    kw = (
        {"trim_lift_N": trim.lift_N, "alpha_rad": _alpha_guess(design, speed_m_s)}
        if trim.lift_N is not None
        else {"alpha_rad": math.radians(trim.alpha_deg)}
    )
    return linearize(case, speed_m_s=speed_m_s, **kw)


def _selected(model, design, case):
    """The model's system with the design's surface as its only one (as the design's)."""
    from aeroservo.workflows.stages import selected_surface

    surface = selected_surface(case, design.spec)
    return (model if surface is None else model.for_surface(surface)).system


def _surface_authority(case, system, speed_m_s: float):
    from aeroservo.design.authority import QUASI_STATIC_GRADIENT_M, surface_authority
    from aeroservo.verify.ladder import design_gust_velocity_m_s

    limits = {s.name: (s.max_deflection_rad, s.max_rate_rad_s) for s in case.surfaces}
    gust = design_gust_velocity_m_s(QUASI_STATIC_GRADIENT_M, case.flight.air_density_kg_m3)
    return surface_authority(system, speed_m_s, limits, design_gust_m_s=gust)


def _twist_row(g, auth):
    from aeroservo.report import requirement

    r = g.min_rbm_rms_reduction
    allowed = 1.0 if g.max_tip_twist_rms_ratio is None else g.max_tip_twist_rms_ratio
    return requirement(
        "quasi-static authority: tip twist ratio at the required root-bending-moment cut",
        achieved=auth.twist_ratio(r),
        required=allowed,
        unit="1",
        sense="<=",
        where=f"static gains of the linear model at {g.speed_m_s:g} m/s (any law)",
        note=(
            f"a steady {100 * r:.0f} % cut needs {auth.aileron_per_gust(r):.3g} rad of "
            f"aileron per m/s of gust; the largest cut with no twist rise is "
            f"{100 * auth.max_reduction_without_twist_rise:.0f} %"
        ),
    )


def _surfaces_row(g, several):
    """The twist-neutral cut within the limits in the gust case's own field: a 1-cos gust's
    peak and gradient; turbulence's 3-sigma peak, moving at its von Kármán corner ``V / L``
    (the gradient ``pi L / 2`` gives that rate); the design-gust line in the note."""
    import dataclasses

    from aeroservo.report import requirement

    if g.kind == "von_karman":
        peak, gradient, field = 3.0 * g.intensity_m_s, math.pi * g.length_m / 2.0, "3-sigma"
    else:
        peak, gradient, field = g.intensity_m_s, g.length_m, "peak"
    here = dataclasses.replace(several, design_gust_m_s=peak, gust_gradient_m=gradient)
    return requirement(
        f"quasi-static authority of {' + '.join(several.surfaces)}: root-bending-moment cut "
        "with the tip twist unchanged",
        achieved=here.twist_neutral.reduction,
        required=g.min_rbm_rms_reduction,
        unit="1",
        sense=">=",
        where=(
            f"static gains at {g.speed_m_s:g} m/s, the limits at the gust's {field} "
            f"{peak:.3g} m/s (any law)"
        ),
        note=several.describe(),
    )


def _alpha_guess(design, speed_m_s: float) -> float:
    """Trim guess at a speed: the nearest design model's angle scaled by (V_d / V)^2."""
    if not design.linear_models:
        return math.radians(2.0)
    v = min(design.linear_models, key=lambda s: abs(s - speed_m_s))
    return design.linear_models[v].operating_point["alpha_rad"] * (v / speed_m_s) ** 2
