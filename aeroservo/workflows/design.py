"""Design a flutter-suppression controller for a case: the whole chain, certified.

``design_controller(case, spec)``: the open-loop flutter speed (:func:`flutter_sweep`, trimmed
as the spec says), the linear models at the design speeds (:func:`linearize`), the design
plants and their reductions, the multi-model synthesis on the reduced plants, and the
certificate of the result on every **full-order** plant, with pass/fail per requirement
(a requirement not met is reported with the measured value, never raised).
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from aeroservo import signals
from aeroservo.controllers import Actuator, StateSpaceController, StaticOutputFeedback
from aeroservo.design.certificate import certify
from aeroservo.design.output_feedback import ControllerStructure, synthesize
from aeroservo.design.plant import design_plant
from aeroservo.design.reduce import reduce_plant
from aeroservo.design.spec import DesignSpec, load_spec
from aeroservo.errors import CaseError, DivergenceError

__all__ = ["DesignResult", "design_controller"]


@dataclasses.dataclass(frozen=True, eq=False)
class DesignResult:
    """Outcome of :func:`design_controller` (SI units).

    Attributes
    ----------
    spec : DesignSpec
    open_loop_flutter_speed_m_s : float
    design_speeds_m_s : ndarray
    synthesis : SynthesisResult
    reductions : list of DesignReduction
    certificates : list of Certificate
        One per design speed, on the full-order plant.
    requirements : list of dict
        ``name``, ``required``, ``measured``, ``passed``.
    controller : dict
        The controller's ``to_dict()`` (the body of the agreed file format).
    law : aeroservo.controllers.Controller
        The designed law (``save_controller`` writes it).
    seconds : dict
        Wall times of the stages [s].
    """

    spec: DesignSpec
    open_loop_flutter_speed_m_s: float
    design_speeds_m_s: np.ndarray
    synthesis: object
    reductions: list
    certificates: list
    requirements: list
    controller: dict
    seconds: dict
    law: object = None

    def to_json(self) -> dict:
        certs = self.certificates
        return {
            "structure": self.spec.structure,
            "gains": self.controller.get("gains"),
            "statespace": self.controller.get("statespace"),
            "gain_schedule": self.controller.get("gain_schedule"),
            "design_speeds_m_s": self.design_speeds_m_s.tolist(),
            "open_loop_flutter_speed_m_s": self.open_loop_flutter_speed_m_s,
            "min_damping_ratio": min(c.min_damping_ratio for c in certs),
            "flutter_branch_min_damping_ratio": min(c.flutter_branch_damping_ratio for c in certs),
            "spectral_radius_max": max(c.spectral_radius for c in certs),
            "gain_margin_db": min(c.gain_margin_db for c in certs),
            "phase_margin_deg": min(abs(c.phase_margin_deg) for c in certs),
            "disk_margins": [
                {
                    "speed_m_s": c.speed_m_s,
                    "disk_margin": c.disk_margin,
                    "gain_margin_db": c.disk_gain_margin_db,
                    "phase_margin_deg": c.disk_phase_margin_deg,
                }
                for c in certs
            ],
            # the closed-loop sweep belongs to VERIFY (issue 8 item 6); null until it lands
            "closed_loop_flutter_speed_m_s": None,
            "certificates": [c.to_json() for c in certs],
            "reductions": [r.to_json() for r in self.reductions],
            "requirements": self.requirements,
            "all_met": all(r["passed"] for r in self.requirements),
            "synthesis": None
            if self.synthesis is None
            else {
                "objective": self.synthesis.objective,
                "h2_norms_reduced": self.synthesis.h2_norms.tolist(),
                "starts": self.synthesis.starts,
            },
            "seconds": self.seconds,
        }


def _design_speeds(spec: DesignSpec, flutter_m_s: float) -> np.ndarray:
    if spec.speeds.speeds_m_s:
        return np.array(sorted(spec.speeds.speeds_m_s), dtype=float)
    top = spec.speeds.max_flutter_ratio * flutter_m_s
    if top <= spec.speeds.min_m_s:
        raise CaseError(
            f"speeds.max_flutter_ratio = {spec.speeds.max_flutter_ratio}: the top speed "
            f"{top:.1f} m/s is below speeds.min_m_s = {spec.speeds.min_m_s}"
        )
    return np.linspace(spec.speeds.min_m_s, top, spec.speeds.count)


def _trim_kwargs(spec: DesignSpec, alpha_guess: float) -> dict:
    if spec.trim.lift_N is not None:
        return {"trim_lift_N": spec.trim.lift_N, "alpha_rad": alpha_guess}
    return {"alpha_rad": math.radians(spec.trim.alpha_deg)}


def _requirements(spec: DesignSpec, certs) -> list[dict]:
    req = spec.requirements
    rows = [
        (
            "all design speeds stable (spectral radius < 1)",
            1.0,
            max(c.spectral_radius for c in certs),
            lambda m, r: m < r,
        ),
        (
            "flutter_branch_min_damping_ratio",
            req.flutter_branch_min_damping_ratio,
            min(c.flutter_branch_damping_ratio for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "min_damping_ratio",
            req.min_damping_ratio,
            min(c.min_damping_ratio for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "gain_margin_db",
            req.gain_margin_db,
            min(c.gain_margin_db for c in certs),
            lambda m, r: m >= r,
        ),
        (
            "phase_margin_deg",
            req.phase_margin_deg,
            min(abs(c.phase_margin_deg) for c in certs),
            lambda m, r: m >= r,
        ),
    ]
    out = []
    for name, required, measured, ok in rows:
        measured = float(measured)
        out.append(
            {
                "name": name,
                "required": required,
                "measured": measured if math.isfinite(measured) else str(measured),
                "passed": bool(ok(measured, required)),
                "shortfall": None if ok(measured, required) else float(required - measured),
            }
        )
    return out


def design_controller(case, spec, *, progress=None) -> DesignResult:
    """Design, then certify on the full-order models (see the module notes).

    Parameters
    ----------
    case : WingCase or str
        Case or preset name / TOML path.
    spec : DesignSpec or str
        Spec or preset name (``velocity-multipoint``, ``static-two-sensor``) / TOML path.
    progress : callable, optional
        ``progress(message)`` after each stage.

    Returns
    -------
    DesignResult
    """
    from aeroservo.aeroelastic.flutter import flutter_sweep
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.config import load_case
    from aeroservo.controllers import close_loop
    from aeroservo.linear.linearize import linearize

    say = progress or (lambda message: None)
    if isinstance(case, str):
        case = load_case(case)
    if not isinstance(spec, DesignSpec):
        spec = load_spec(spec)
    if spec.structure == "lqr":
        raise CaseError(
            "structure = 'lqr': a full-state law cannot be flown from sensors; it is the "
            "benchmark aeroservo.design.lqr_design (use 'lqg' for a sensor-based design)"
        )
    if not case.aileron.enabled:
        raise CaseError("aileron.enabled = false: a design needs the aileron")
    times = {}
    t0 = time.perf_counter()
    alpha0 = math.radians(2.0) if spec.trim.alpha_deg is None else math.radians(spec.trim.alpha_deg)
    if spec.speeds.open_loop_flutter_m_s is not None:
        v_f = spec.speeds.open_loop_flutter_m_s
        w_f = spec.speeds.open_loop_flutter_frequency_rad_s
    else:
        sweep = flutter_sweep(
            case, [60.0, 90.0, 120.0], speed_tol_m_s=1.0, **_trim_kwargs(spec, alpha0)
        )
        if sweep.flutter_speed_m_s is None:
            raise CaseError("no open-loop flutter speed in 60-120 m/s: nothing to suppress here")
        v_f, w_f = sweep.flutter_speed_m_s, sweep.flutter_frequency_rad_s
    times["open_loop_flutter_s"] = time.perf_counter() - t0
    say(f"open-loop flutter {v_f:.1f} m/s")
    speeds = _design_speeds(spec, v_f)
    mx = math.radians(case.aileron.max_deflection_deg)
    mr = math.radians(case.aileron.max_rate_deg_s)
    actuator = Actuator(max_deflection_rad=mx, max_rate_rad_s=mr)
    perf = {signals.TIP_TWIST: math.radians(spec.objective.max_tip_twist_deg)}
    models, fulls, reds, refs = [], [], [], []
    alpha_prev, v_prev = None, None
    t_lin = t_red = 0.0
    for v in speeds:
        guess = alpha0 if alpha_prev is None else alpha_prev * (v_prev / v) ** 2
        ts = time.perf_counter()
        try:
            model = linearize(case, speed_m_s=float(v), **_trim_kwargs(spec, guess))
        except DivergenceError:
            # the trim's second probe is 0.5 deg above the guess, which at high speed can
            # leave the model's range: start 0.5 deg lower (as the flutter sweep does)
            lower = _trim_kwargs(spec, guess - math.radians(0.5))
            model = linearize(case, speed_m_s=float(v), **lower)
        alpha_prev, v_prev = model.operating_point["alpha_rad"], float(v)
        z, vecs, _ = model.eigen()
        s = np.log(z.astype(complex)) / model.dt_s
        k = int(np.argmin(np.abs(np.abs(s) - w_f)))
        sl = model.structural_slice()
        refs.append((np.arange(sl.start, sl.stop), vecs[sl, k]))
        t_lin += time.perf_counter() - ts
        ts = time.perf_counter()
        full = design_plant(
            model.system,
            spec.sensors,
            perf,
            max_deflection_rad=mx,
            max_rate_rad_s=mr,
            gust_intensity_m2_s=spec.objective.gust_intensity_m2_s,
            speed_m_s=float(v),
        )
        red = reduce_plant(full, hankel_tol=spec.objective.hankel_tol)
        t_red += time.perf_counter() - ts
        models.append(model)
        fulls.append(full)
        reds.append(red)
        say(f"{v:.1f} m/s: {full.system.nstates} -> {red.order} states")
    times["linearise_s"], times["reduce_s"] = t_lin, t_red
    structure = ControllerStructure(
        tuple(spec.sensors),
        tuple(spec.gain_bounds),
        n_states=spec.order,
        schedule=spec.schedule,
        reference_speed_m_s=float(np.mean(speeds)),
    )
    t2 = time.perf_counter()
    synthesis = synthesize(
        [r.plant for r in reds],
        structure,
        decay_rate_1_s=spec.objective.decay_rate_1_s,
        n_starts=spec.objective.n_starts,
        seed=spec.objective.seed,
    )
    times["synthesis_s"] = time.perf_counter() - t2
    say(f"synthesis objective {synthesis.objective:.4g}")
    law = _controller(spec, structure, synthesis, speeds)
    t3 = time.perf_counter()
    certs = []
    for model, full, ref in zip(models, fulls, refs, strict=True):
        labels = list(model.system.state_labels)
        circ = math.pi * model.operating_point["speed_m_s"] * case.geometry.root_chord_m

        def select(zv, V, labels=labels, n_q=model.n_q, circ=circ):
            return structural_mode_mask(zv, V, labels, n_q, circ)

        flown = law.for_march(speed_m_s=full.speed_m_s, dt_s=full.dt_s)
        loop = close_loop(model.system, law, speed_m_s=full.speed_m_s, actuator=actuator)
        certs.append(
            certify(
                full,
                flown.realisation(),
                select_modes=select,
                flutter_reference=ref,
                closed_loop_A=np.asarray(loop.A),
            )
        )
    times["certificate_s"] = time.perf_counter() - t3
    times["total_s"] = time.perf_counter() - t0
    controller = law.to_dict()
    return DesignResult(
        spec=spec,
        open_loop_flutter_speed_m_s=float(v_f),
        design_speeds_m_s=speeds,
        synthesis=synthesis,
        reductions=reds,
        certificates=certs,
        requirements=_requirements(spec, certs),
        controller=controller,
        seconds=times,
        law=law,
    )


def _controller(spec, structure, synthesis, speeds):
    """The designed law as a controller the march flies (aeroservo.controllers).

    A scheduled static law is stored as its gains at the design speeds; the march flies
    them linearly interpolated in speed (exact for ``schedule = "linear"``, a
    piecewise-linear approximation of the quadratic within the design range)."""
    if structure.n_states == 0:
        coeffs = structure.gains_si(synthesis.theta)
        if structure.schedule == "none":
            return StaticOutputFeedback(sensors=tuple(spec.sensors), gains=coeffs[:1])
        table = np.array([structure.basis(float(v)) @ coeffs for v in speeds])
        return StaticOutputFeedback(
            sensors=tuple(spec.sensors),
            gains=table[:1],
            schedule_speeds_m_s=np.asarray(speeds, dtype=float),
            schedule_gains=table,
        )
    Ac, Bc, Cc, Dc = structure.continuous(synthesis.theta)
    return StateSpaceController(A=Ac, B=Bc, C=Cc, D=Dc, sensors=tuple(spec.sensors), dt_s=0.0)
