"""The clearance report (``aeroservo.report.Report``) of a verification.

Fills the report's data model from a :class:`~aeroservo.verify.results.VerificationResult`,
optionally with the open- and closed-loop flutter sweeps (any result with the attributes of
``aeroservo.aeroelastic.FlutterResult``) and extra sections a design adds (spec, plant,
margins, root loci: pass them as keyword arguments of :class:`aeroservo.report.Report`).
Requirements: one row per requirement and run kind, worst over the runs, so a run that did
not meet one shows as "not met" with its shortfall, never as an exception.
"""

from __future__ import annotations

import math

import numpy as np

from aeroservo import signals
from aeroservo.verify.results import GUST_SIGNALS
from aeroservo.verify.stats import rms

__all__ = [
    "controller_summary",
    "design_sections",
    "envelope_report",
    "envelope_sections",
    "gust_rms_tables",
    "synthesis_starts",
    "verification_report",
]


def _root_rows(roots, dt_s: float, **extra) -> list[dict]:
    """Report rows of roots (upper half-plane and real ones), by frequency: ``z`` (``s`` for a
    continuous law) and the frequency and damping ratio of ``s = ln z / dt`` (None for a
    real root at ``z <= 0``, which has no continuous equivalent)."""
    from aeroservo.lti.tracking import damping_ratio

    rows = []
    for r in np.asarray(roots, dtype=complex):
        if r.imag < -1e-12 * max(abs(r), 1.0):
            continue
        real_negative = dt_s > 0 and r.real <= 0 and abs(r.imag) <= 1e-12 * max(abs(r), 1.0)
        s = None if real_negative else (complex(np.log(r)) / dt_s if dt_s > 0 else complex(r))
        rows.append(
            extra
            | {
                "real": float(r.real),
                "imag": float(max(r.imag, 0.0)),
                "frequency_rad_s": None if s is None else float(abs(s)),
                "damping_ratio": None if s is None else float(damping_ratio(s)),
            }
        )
    return sorted(rows, key=lambda d: (d["frequency_rad_s"] is None, d["frequency_rad_s"] or 0))


def _statespace_roots(A, B, C, D, dt_s: float, sensors, outputs=()) -> tuple[list, list]:
    """Poles of ``A`` and, per sensor, the transmission zeros of its channel to each output
    (python-control's zeros of the channel's minimal realisation: a mode the channel does
    not reach is no zero of it); with several outputs each row's ``sensor`` reads
    ``"<sensor> -> <output>"``."""
    import control as ct

    n = A.shape[0]
    if n == 0:
        return [], []
    zeros = []
    several = len(outputs) > 1
    for i in range(C.shape[0] if several else 1):
        for j, sensor in enumerate(sensors):
            channel = ct.ss(
                A, B[:, j : j + 1], C[i : i + 1], D[i : i + 1, j : j + 1], dt_s if dt_s > 0 else 0
            )
            label = f"{sensor} -> {outputs[i]}" if several else sensor
            zeros += _root_rows(channel.minreal().zeros(), dt_s, sensor=label)
    return _root_rows(np.linalg.eigvals(A), dt_s), zeros


#: Unit of a surface's own signal (``<surface>_command_rad``, ``_deflection_rad``,
#: ``_rate_rad_s``) by its suffix: the vocabulary names the aileron's only.
_SURFACE_UNITS = (("_command_rad", "rad"), ("_deflection_rad", "rad"), ("_rate_rad_s", "rad/s"))


def _surface_units(names) -> dict:
    """Units of the surfaces' signals among ``names`` that the vocabulary does not know."""
    out = {}
    for n in names:
        unit = next((u for suffix, u in _SURFACE_UNITS if n.endswith(suffix)), None)
        if unit is not None and signals.canonical(n) not in signals.UNITS:
            out[n] = unit
    return out


def controller_summary(controller, file_name: str = ""):
    """``report.ControllerSummary`` of a controller (its file dict); a state-space law with
    its poles and channel zeros (the report summarises its matrices, never prints them),
    ``file_name`` the controller file the report links.

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify import thesis_velocity_law
    >>> law = thesis_velocity_law(load_case("luton1991"), -5.0, 50.0, [100.0, 125.0])
    >>> summary = controller_summary(law)
    >>> summary.kind, summary.schedule_speeds_m_s.tolist()
    ('static', [100.0, 125.0])
    """
    from aeroservo.report import ControllerSummary

    d = controller.to_dict()
    kind = d["kind"]
    sensors = tuple(d["sensors"])
    outputs = tuple(d.get("outputs") or (signals.AILERON_COMMAND,))
    named = {"outputs": outputs, "units": _surface_units(outputs)}
    if kind == "speed_bands":
        return ControllerSummary(
            kind,
            sensors,
            bands=tuple(controller_summary(law) for law in controller.laws),
            band_edges_m_s=np.asarray(controller.edges_m_s, dtype=float),
            file_name=file_name,
        )
    if kind == "statespace":
        ss = d["statespace"]
        A, B, C, D = (np.atleast_2d(np.asarray(ss[k], dtype=float)) for k in "ABCD")
        dt = float(ss.get("dt_s", 0.0))
        n = A.shape[0] if A.size else 0
        if n == 0 and dt == 0.0:  # a static gain matrix (a law on several surfaces)
            return ControllerSummary(
                "static", sensors, gains=D.reshape(len(outputs), -1), file_name=file_name, **named
            )
        poles, zeros = _statespace_roots(
            A.reshape(n, n), B.reshape(n, -1), C.reshape(-1, n), D, dt, sensors, outputs
        )
        return ControllerSummary(
            kind,
            sensors,
            **named,
            A=A,
            B=np.asarray(ss["B"], dtype=float),
            C=np.asarray(ss["C"], dtype=float),
            D=np.asarray(ss["D"], dtype=float),
            dt_s=dt,
            states=tuple(ss.get("states", ())),
            file_name=file_name,
            poles=tuple(poles),
            zeros=tuple(zeros),
        )
    sched = d.get("gain_schedule")
    return ControllerSummary(
        kind,
        sensors,
        gains=np.asarray(d["gains"], dtype=float),
        schedule_speeds_m_s=None if sched is None else np.asarray(sched["speeds_m_s"]),
        schedule_gains=None
        if sched is None
        else np.asarray(sched["gains"], dtype=float).reshape(len(sched["speeds_m_s"]), 1, -1),
        file_name=file_name,
    )


def gust_rms_tables(result) -> tuple:
    """``report.GustRMS`` per gust case of a verification: the nonlinear march's RMS open
    vs closed loop (:data:`GUST_SIGNALS`), then the same from the linear model's histories
    in the same field (source ``"linear model"``).

    Examples
    --------
    A verification without gust runs has no tables:

    >>> from aeroservo.verify.results import VerificationResult
    >>> gust_rms_tables(VerificationResult("luton1991", {}, {}, [], (), (), {}, 0.0))
    ()
    """
    from aeroservo.report import GustRMS

    out = []
    names = tuple(GUST_SIGNALS)
    for source, attr in (("nonlinear march", "nonlinear"), ("linear model", "linear")):
        for g, o, c in result.gust_pairs():
            ho, hc = getattr(o, attr), getattr(c, attr)
            if not all(s in ho and s in hc for s in names):
                continue
            out.append(
                GustRMS(
                    case=g.describe(),
                    speed_m_s=g.speed_m_s,
                    signals=names,
                    open_loop_rms=np.array([rms(ho[s]) for s in names]),
                    closed_loop_rms=np.array([rms(hc[s]) for s in names]),
                    source=source,
                )
            )
    return tuple(out)


def _mode_notes(runs) -> tuple:
    """One note per run whose dominant fitted mode is not the reported (least-damped) one:
    the table shows the least-damped mode, the note the dominant one beside its linear
    value (both are checked)."""
    out = []
    for r in runs:
        extra = [m for m in getattr(r, "fitted_modes", ()) if m.get("select") == "dominant"]
        for m in extra:
            zl = m["linear_damping_ratio"]
            out.append(
                f"{r.name}: the dominant mode of the response, {m['frequency_rad_s']:.2f} "
                f"rad/s, has ζ {'(no predicted pole)' if zl is None else f'{zl:.4f}'} linear and "
                f"{m['nonlinear_damping_ratio']:.4f} fitted to the march (the table shows the "
                "least-damped mode the response holds)"
            )
    return tuple(out)


def _worst(values, sense):
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return None
    return min(vals) if sense == ">=" else max(vals)


def verification_report(
    result,
    *,
    controller=None,
    open_loop_flutter=None,
    closed_loop_flutter=None,
    title: str | None = None,
    stage_seconds: dict | None = None,
    notes: tuple = (),
    extra_requirements: tuple = (),
    envelope=None,
    **sections,
):
    """A :class:`aeroservo.report.Report` of a verification (and the sweeps given).

    Parameters
    ----------
    result : VerificationResult
    controller : Controller, optional
        For the controller section (gains or A, B, C, D).
    open_loop_flutter, closed_loop_flutter : FlutterResult, optional
    title : str, optional
    stage_seconds : dict, optional
        Stage name -> wall time [s]; the verification's own time is added.
    notes : tuple of str
    extra_requirements : tuple of Requirement
        E.g. the design's requirements, placed first.
    envelope : EnvelopeCertificate, optional
        Its curve, loop figures and requirement rows (:func:`envelope_sections`), after
        ``extra_requirements``.
    **sections
        Further ``Report`` fields (``spec``, ``plant``, ``margins``, ``root_loci``).

    Returns
    -------
    aeroservo.report.Report

    Examples
    --------
    A verification whose one speed had no equilibrium fails its one requirement:

    >>> import math
    >>> import numpy as np
    >>> from aeroservo.verify.results import VerificationResult, failed_run
    >>> run = failed_run("kick_170mps_closed", 170.0, "no static equilibrium: tip beyond range")
    >>> result = VerificationResult(
    ...     "luton1991", {}, {}, np.array([170.0]), (run,), (), {}, 0.0,
    ...     aileron_limits=(math.radians(10.0), 1.0),
    ... )
    >>> report = verification_report(result)
    >>> report.verdict, [q.passed for q in report.requirements]
    ('FAIL', [False])
    """
    from aeroservo.report import (
        ActuatorUsage,
        FlutterBranches,
        Report,
        VerificationRun,
        requirement,
    )

    closed = result.closed_loop_runs
    kick = [r for r in closed if r.nonlinear_damping_ratio is not None or "kick" in r.name]
    reqs = list(extra_requirements)
    if envelope is not None:
        env = envelope_sections(envelope)
        reqs += list(env.pop("requirements"))
        sections = {**env, **sections}
    # --- per requirement, the worst closed-loop run
    by_name: dict[str, list] = {}
    for r in closed:
        for c in r.checks:
            by_name.setdefault(c.name, []).append((r, c))
    for name, items in by_name.items():
        c0 = items[0][1]
        achieved = _worst([c.achieved for _, c in items], c0.sense)
        failed = [(r, c) for r, c in items if c.passed is False]
        where = f"{len(items)} closed-loop runs"
        if failed:
            where += "; not met: " + ", ".join(f"{r.name}" for r, _ in failed)
        note = "; ".join(c.reason for _, c in failed[:3] if c.reason)
        if name == "march completed" and failed:
            achieved = 0.0
        reqs.append(
            requirement(
                name,
                achieved=achieved,
                required=c0.required,
                unit=c0.unit,
                sense=c0.sense,
                where=where,
                note=note,
            )
        )
    # --- runs, linear beside nonlinear
    runs = []
    for r in result.runs:
        if r.time_s.size == 0:  # not flown (no equilibrium): in the requirements only
            continue
        runs.append(
            VerificationRun(
                name=r.name,
                speed_m_s=r.speed_m_s,
                time_s=r.time_s,
                linear={k: v for k, v in r.linear.items()},
                nonlinear={k: v for k, v in r.nonlinear.items() if k in r.linear},
                units=_surface_units(r.linear),
                disturbance=f"{r.disturbance} ({r.loop} loop)",
                linear_damping_ratio=r.linear_damping_ratio,
                nonlinear_damping_ratio=r.nonlinear_damping_ratio,
                frequency_rad_s=r.nonlinear_frequency_rad_s,
                passed=r.passed,
            )
        )
    gust = list(gust_rms_tables(result))
    actuator = None
    if closed:
        max_defl, max_rate = result.aileron_limits
        actuator = ActuatorUsage(
            runs=tuple(r.name for r in closed),
            peak_deflection_rad=np.array([r.max_aileron_command_rad for r in closed]),
            peak_rate_rad_s=np.array([r.max_aileron_rate_rad_s for r in closed]),
            deflection_limit_rad=max_defl,
            rate_limit_rad_s=max_rate,
        )
    stages = dict(stage_seconds or {})
    stages.setdefault("nonlinear verification", float(result.seconds))
    notes = tuple(notes) + _mode_notes(result.runs)
    n_pass = sum(1 for r in closed if r.passed)
    summary = (
        f"{len(closed)} closed-loop nonlinear runs at {len(result.speeds_m_s)} speeds "
        f"({', '.join(f'{v:g}' for v in result.speeds_m_s)} m/s), each beside the linear "
        f"closed-loop prediction of the same full-order model; {n_pass} passed. "
        f"Kick runs: {len(kick)}; gust cases: {len(result.gust_cases)}."
    )
    return Report(
        title=title or f"Clearance report, {result.case_name}",
        case_name=result.case_name,
        summary=summary,
        controller=None if controller is None else controller_summary(controller),
        requirements=tuple(reqs),
        open_loop_flutter=None
        if open_loop_flutter is None
        else FlutterBranches.from_sweep(open_loop_flutter, "open loop"),
        closed_loop_flutter=None
        if closed_loop_flutter is None
        else FlutterBranches.from_sweep(closed_loop_flutter, "closed loop"),
        runs=tuple(runs),
        gust_rms=tuple(gust),
        actuator=actuator,
        stage_seconds=stages,
        notes=notes,
        **{"root_loci": tuple(getattr(result, "root_loci", ())), **sections},
    )


def design_sections(design) -> dict:
    """Report sections of a design result (``aeroservo.workflows.design.DesignResult``, read
    by attribute): ``spec``, ``plant`` (reductions per design speed), ``margins`` (per design
    speed, full-order certificates) and the design's requirements as ``extra_requirements``.

    Pass the returned dict's items to :func:`verification_report` as keyword arguments.

    Examples
    --------
    A design result is read by attribute; one with only a requirement row:

    >>> from types import SimpleNamespace
    >>> design = SimpleNamespace(
    ...     requirements=[{"name": "gain margin dB", "measured": 7.5, "required": 6.0}]
    ... )
    >>> (row,) = design_sections(design)["extra_requirements"]
    >>> row.unit, row.sense, row.passed
    ('dB', '>=', True)
    """
    from aeroservo.report import MarginsVsSpeed, PlantSummary, Reduction, requirement

    out: dict = {}
    spec = getattr(design, "spec", None)
    if spec is not None:
        out["spec"] = spec.model_dump() if hasattr(spec, "model_dump") else dict(spec)
    speeds = np.asarray(getattr(design, "design_speeds_m_s", []), dtype=float)
    reds = list(getattr(design, "reductions", []) or [])
    if reds:
        rows = []
        for i, r in enumerate(reds):
            bound = getattr(r, "error_bound", None)
            rows.append(
                Reduction(
                    # the reduction's own plant speed (an LQG reduces one speed only)
                    speed_m_s=float(getattr(getattr(r, "plant", None), "speed_m_s", math.nan))
                    if getattr(r, "plant", None) is not None
                    else (float(speeds[i]) if i < speeds.size else math.nan),
                    full_order=int(r.full_order),
                    reduced_order=int(r.order),
                    n_unstable=int(getattr(r, "n_unstable", 0)),
                    error_bound=None if bound is None else float(bound),
                )
            )
        plant = getattr(reds[0], "plant", None)
        names = {}
        for field in ("inputs", "measured_outputs", "performance_outputs"):
            value = getattr(plant, field, None)
            if value is not None:
                names[field] = tuple(str(v) for v in value)
        try:
            out["plant"] = PlantSummary(
                description=f"design plant at {speeds.size} design speeds, reduced by balanced "
                "truncation of the stable part (unstable part kept exactly)",
                dt_s=float(getattr(plant, "dt_s", 0.0) or 0.0),
                reductions=tuple(rows),
                **names,
            )
        except Exception:  # signal names outside the report's vocabulary: reductions only
            out["plant"] = PlantSummary(
                description="design plant (reductions per design speed)", reductions=tuple(rows)
            )
    certs = list(getattr(design, "certificates", []) or [])
    if certs:
        req = getattr(spec, "requirements", None)
        out["margins"] = MarginsVsSpeed(
            speeds_m_s=np.array([c.speed_m_s for c in certs]),
            gain_margin_db=np.array([c.gain_margin_db for c in certs], dtype=float),
            phase_margin_deg=np.array([abs(c.phase_margin_deg) for c in certs], dtype=float),
            disk_margin=np.array([c.disk_margin for c in certs], dtype=float),
            disk_gain_margin_db=np.array([c.disk_gain_margin_db for c in certs], dtype=float),
            disk_phase_margin_deg=np.array([c.disk_phase_margin_deg for c in certs], dtype=float),
            required_gain_margin_db=getattr(req, "gain_margin_db", None),
            required_phase_margin_deg=getattr(req, "phase_margin_deg", None),
            **{
                f"multiloop_{k}": np.array(
                    [getattr(c, f"multiloop_{k}", math.nan) for c in certs], dtype=float
                )
                for k in ("disk_margin", "disk_gain_margin_db", "disk_phase_margin_deg")
            },
        )
    synthesis = synthesis_starts(getattr(design, "synthesis", None))
    if synthesis:
        out["synthesis"] = synthesis
    rows = []
    for r in getattr(design, "requirements", []) or []:
        measured = r.get("measured")
        measured = measured if isinstance(measured, (int, float)) else math.nan
        sense = "<=" if ("spectral radius" in r["name"] or "peak" in r["name"]) else ">="
        where = f"design, worst over {speeds.size} design speeds (full-order models)"
        if r["name"].startswith("gust loads at "):  # design.gla's prediction: its own sense
            sense, where = r["sense"], "design, linear prediction on the full-order loop"
        rows.append(
            requirement(
                r["name"],
                achieved=measured,
                required=float(r["required"]),
                unit=_row_unit(r["name"]),
                sense=sense,
                where=where,
            )
        )
    out["extra_requirements"] = tuple(rows)
    return out


def _row_unit(name: str) -> str:
    """The unit a design requirement's name implies (``[deg/s]``, ``[deg]``, dB, steps)."""
    if name.endswith("[deg/s]"):
        return "deg/s"
    if "db" in name.lower():
        return "dB"
    if "deg" in name:
        return "deg"
    return "steps" if "steps" in name else "1"


def synthesis_starts(synthesis) -> tuple:
    """``report.SynthesisStart`` per IPOPT start of a fixed-structure synthesis (read by
    attribute: ``starts``, ``solver``); () for a synthesis without starts (LQG, LQR).

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> from aeroservo.verify.report import synthesis_starts
    >>> syn = SimpleNamespace(starts=[{"ipopt_status": "Infeasible_Problem_Detected",
    ...     "converged": False, "ipopt_iterations": 12, "constraint_violation": 3.2,
    ...     "objective": None}], solver={"start": 0})
    >>> (s,) = synthesis_starts(syn)
    >>> s.status, s.converged, s.kept
    ('Infeasible_Problem_Detected', False, True)
    """
    from aeroservo.report import SynthesisStart

    if not isinstance(getattr(synthesis, "starts", None), list):
        return ()
    starts = [r for r in synthesis.starts if "ipopt_status" in r]
    kept = (getattr(synthesis, "solver", None) or {}).get("start")
    return tuple(
        SynthesisStart(
            start=k,
            status=r["ipopt_status"],
            converged=bool(r.get("converged", False)),
            iterations=r.get("ipopt_iterations"),
            constraint_violation=r.get("constraint_violation"),
            objective=r.get("objective"),
            kept=k == kept,
            from_start=bool(r.get("from_start", False)),
            seconds=r.get("seconds"),
        )
        for k, r in enumerate(starts)
    )


def _envelope_rows(cert) -> list:
    """The envelope certificate's requirement rows (worst over the envelope, where)."""
    from aeroservo.report import requirement

    req, worst = cert.requirements, cert.worst()
    top = cert.v_max_m_s

    def at(name):
        v = worst[name][1]
        return "" if not math.isfinite(v) else f"worst at {v:.1f} m/s"

    absolute, robust = cert.absolute_flutter_speed_m_s, cert.robust_flutter_speed_m_s
    rows = [
        requirement(
            "envelope: closed loop stable (absolute flutter speed)",
            achieved=top if absolute is None else absolute,
            required=top,
            unit="m/s",
            where=f"{len(cert.points)} speeds, {cert.v_min_m_s:.1f} to {top:.1f} m/s",
            note="" if absolute is None else f"unstable from {absolute:.1f} m/s",
        ),
        requirement(
            "envelope: margins met (robust flutter speed)",
            achieved=top if robust is None else robust,
            required=top,
            unit="m/s",
            note="" if robust is None else f"a margin short from {robust:.1f} m/s",
        ),
        requirement(
            "envelope: eigenvalue and Nyquist counts agree",
            achieved=float(all(p.certificate.stability_agrees for p in cert.points)),
            required=1.0,
            unit="",
        ),
        requirement(
            "envelope: modes tracked continuously",
            achieved=float(not cert.unresolved_m_s),
            required=1.0,
            unit="",
            note="; ".join(f"{a:.2f}-{b:.2f} m/s" for a, b in cert.unresolved_m_s),
        ),
        requirement(
            "envelope: min_damping_ratio",
            achieved=worst["min_damping_ratio"][0],
            required=req.min_damping_ratio,
            unit="1",
            where=at("min_damping_ratio"),
        ),
    ]
    checks = [
        ("gain_margin_db (at the actuator)", "gain_margin_db", req.gain_margin_db, "dB", ">="),
        (
            "phase_margin_deg (at the actuator)",
            "phase_margin_deg",
            req.phase_margin_deg,
            "deg",
            ">=",
        ),
        (
            "delay_margin_steps (at the actuator)",
            "delay_margin_steps",
            req.delay_margin_steps,
            "steps",
            ">=",
        ),
        (
            "sensitivity_peak_db (at the actuator)",
            "sensitivity_peak_db",
            req.sensitivity_peak_db,
            "dB",
            "<=",
        ),
    ]
    if getattr(req, "disk_margin_db", None) is not None:  # every sensor perturbed at once
        checks.append(
            (
                "disk_margin_db (multiloop at the sensors)",
                "multiloop_disk_margin_db",
                req.disk_margin_db,
                "dB",
                ">=",
            )
        )
    for name, key, required, unit, sense in checks:
        rows.append(
            requirement(
                f"envelope: {name}",
                achieved=worst[key][0],
                required=required,
                unit=unit,
                sense=sense,
                where=at(key),
            )
        )
    return rows


def envelope_sections(cert) -> dict:
    """Report sections of an envelope certificate: ``envelope`` (the minimum damping
    curve), ``loop`` (Bode, Nyquist, Nichols at the worst gain margin's speed), ``margins``
    (at the actuator, and the multiloop disk margin at the sensors, per stable point; None
    without one) and its ``requirements`` rows.

    Parameters
    ----------
    cert : EnvelopeCertificate

    Returns
    -------
    dict

    Examples
    --------
    >>> from aeroservo.verify.envelope import EnvelopeCertificate, EnvelopeRequirements
    >>> from aeroservo.verify.report import envelope_sections
    >>> cert = EnvelopeCertificate(60.0, 90.0, (), EnvelopeRequirements(), 80.0, 75.0)
    >>> out = envelope_sections(cert)
    >>> out["envelope"].absolute_flutter_speed_m_s, out["requirements"][0].passed
    (80.0, False)
    """
    from aeroservo.report import EnvelopeCurve, LoopResponse, MarginsVsSpeed

    req = cert.requirements
    stable = [p.certificate for p in cert.points if p.certificate.stable]
    margins = None
    if stable:

        def column(f):
            return np.array([f(c) for c in stable], dtype=float)

        margins = MarginsVsSpeed(
            speeds_m_s=column(lambda c: c.speed_m_s),
            gain_margin_db=column(lambda c: c.gain_margin_db),
            phase_margin_deg=column(lambda c: abs(c.phase_margin_deg)),
            disk_margin=column(lambda c: c.disk_margin),
            disk_gain_margin_db=column(lambda c: c.disk_gain_margin_db),
            disk_phase_margin_deg=column(lambda c: c.disk_phase_margin_deg),
            required_gain_margin_db=req.gain_margin_db,
            required_phase_margin_deg=req.phase_margin_deg,
            multiloop_disk_margin=column(lambda c: c.multiloop_disk_margin),
            multiloop_disk_gain_margin_db=column(lambda c: c.multiloop_disk_gain_margin_db),
            multiloop_disk_phase_margin_deg=column(lambda c: c.multiloop_disk_phase_margin_deg),
        )
    loop = None
    if cert.loop is not None:
        L = np.asarray(cert.loop["L"], dtype=complex)
        loop = LoopResponse(
            speed_m_s=float(cert.loop["speed_m_s"]),
            omega_rad_s=np.asarray(cert.loop["omega_rad_s"], dtype=float),
            loop_real=L.real,
            loop_imag=L.imag,
            disk_margin=float(cert.loop["disk_margin"]),
            required_gain_margin_db=req.gain_margin_db,
            required_phase_margin_deg=req.phase_margin_deg,
        )
    return {
        "envelope": EnvelopeCurve(
            speeds_m_s=cert.speeds_m_s,
            min_damping_ratio=cert.min_damping_ratio,
            required_damping_ratio=req.min_damping_ratio,
            design_speeds_m_s=np.asarray(cert.design_speeds_m_s, dtype=float),
            band_edges_m_s=np.asarray(cert.band_edges_m_s, dtype=float),
            absolute_flutter_speed_m_s=cert.absolute_flutter_speed_m_s,
            robust_flutter_speed_m_s=cert.robust_flutter_speed_m_s,
        ),
        "loop": loop,
        "margins": margins,
        "requirements": tuple(_envelope_rows(cert)),
    }


def envelope_report(cert, *, controller=None, case_name: str = "", notes: tuple = ()):
    """A :class:`aeroservo.report.Report` of an envelope certificate alone.

    Parameters
    ----------
    cert : EnvelopeCertificate
    controller : Controller, optional
    case_name : str
    notes : tuple of str

    Returns
    -------
    aeroservo.report.Report

    Examples
    --------
    >>> from aeroservo.verify.envelope import EnvelopeCertificate, EnvelopeRequirements
    >>> from aeroservo.verify.report import envelope_report
    >>> envelope_report(EnvelopeCertificate(60.0, 90.0, (), EnvelopeRequirements(), 80.0,
    ...                                     75.0)).verdict
    'FAIL'
    """
    from aeroservo.report import Report

    sections = envelope_sections(cert)
    summary = (
        f"Envelope certificate {cert.v_min_m_s:.1f} to {cert.v_max_m_s:.1f} m/s: "
        f"{len(cert.points)} full-order linear closed loops, the law flown as the march "
        f"flies it; {'PASS' if cert.passed else 'FAIL'}"
        + ("" if cert.passed else f" ({', '.join(cert.failures)})")
        + "."
    )
    return Report(
        title=f"Envelope certificate, {case_name}" if case_name else "Envelope certificate",
        case_name=case_name,
        summary=summary,
        controller=None if controller is None else controller_summary(controller),
        requirements=sections.pop("requirements"),
        stage_seconds={"envelope certificate": float(cert.seconds)},
        notes=tuple(notes) + tuple(cert.notes),
        **sections,
    )
