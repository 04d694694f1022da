"""Design a flutter-suppression controller for a case: the whole chain, certified.

``design_controller(case, spec)``: the open-loop flutter speed (:func:`flutter_sweep`, trimmed
as the spec says), the linear models at the design speeds (:func:`linearize`), the design
plants and their reductions, the multi-model synthesis on the reduced plants, and the
certificate of the result on every **full-order** plant, the closed-loop flutter speed on
full-order models (:func:`flutter_sweep` with the law in the loop), with pass/fail per
requirement (a requirement not met is reported with the measured value, never raised).

Structures: the fixed-structure laws (``velocity``, ``static-output``, ``fixed-order``) are
optimised over every design speed at once; ``lqg`` is designed at one speed (the spec's
``lqg_speed_m_s``, default the design speed nearest 0.8 x the open-loop flutter speed) on the
reduced plant, carried to continuous time (inverse Tustin) and certified at every speed.
Linear models can be passed in and are returned (``linear_models``), so several designs of
one case share them.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from aeroservo import signals
from aeroservo.controllers import Actuator, StateSpaceController, StaticOutputFeedback
from aeroservo.design.authority import quasi_static_authority
from aeroservo.design.certificate import certify
from aeroservo.design.output_feedback import ControllerStructure, synthesize
from aeroservo.design.plant import design_plant
from aeroservo.design.reduce import reduce_controller, reduce_plant
from aeroservo.design.spec import DesignSpec, LQGPoint, load_spec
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
    closed_loop_flutter_speed_m_s, closed_loop_flutter_frequency_rad_s : float or None
        From full-order linear models with the law in the loop; None when the loop stays
        stable up to ``closed_loop_searched_to_m_s`` (or the search was skipped).
    closed_loop_searched_to_m_s : float or None
        Top of the closed-loop search [m/s].
    closed_loop_sweep : FlutterResult or None
        The closed-loop sweep itself (V-g, V-omega).
    linear_models : dict
        ``{speed [m/s]: LinearModel}`` at the design speeds (reusable by another design).
    authority : list of QuasiStaticAuthority
        Static gains of the root bending moment and tip twist per design speed: what the
        aileron can do against a slow gust (:mod:`aeroservo.design.authority`).
    controller_reductions : list
        LQG: per point, its :class:`~aeroservo.design.reduce.ControllerReduction` (the
        point's ``controller_hankel_tol`` / ``controller_order``), or None (full compensator).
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
    closed_loop_flutter_speed_m_s: float | None = None
    closed_loop_flutter_frequency_rad_s: float | None = None
    closed_loop_searched_to_m_s: float | None = None
    closed_loop_sweep: object = None
    linear_models: dict = dataclasses.field(default_factory=dict)
    authority: list = dataclasses.field(default_factory=list)
    controller_reductions: list = dataclasses.field(default_factory=list)

    def authority_at(self, speed_m_s: float, rtol: float = 0.02):
        """The :class:`~aeroservo.design.authority.QuasiStaticAuthority` of the design speed
        within ``rtol`` of ``speed_m_s`` [m/s], or None."""
        for a in self.authority:
            if abs(a.speed_m_s - speed_m_s) <= rtol * speed_m_s:
                return a
        return None

    def file_record(self) -> dict:
        """The ``design`` entry of the controller file: the spec and the headline numbers."""
        payload = self.to_json()
        keys = (
            "min_damping_ratio",
            "flutter_branch_min_damping_ratio",
            "spectral_radius_max",
            "gain_margin_db",
            "phase_margin_deg",
            "closed_loop_flutter_speed_m_s",
            "requirements",
            "design_speeds_m_s",
        )
        return {"spec": self.spec.model_dump(), "results": {k: payload[k] for k in keys}}

    def to_json(self) -> dict:
        certs = self.certificates
        return {
            "structure": self.spec.structure,
            "gains": self.controller.get("gains"),
            "statespace": self.controller.get("statespace"),
            "gain_schedule": self.controller.get("gain_schedule"),
            "bands": self.controller.get("bands"),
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
            "closed_loop_flutter_speed_m_s": self.closed_loop_flutter_speed_m_s,
            "closed_loop_flutter_frequency_rad_s": self.closed_loop_flutter_frequency_rad_s,
            "closed_loop_searched_to_m_s": self.closed_loop_searched_to_m_s,
            "certificates": [c.to_json() for c in certs],
            "reductions": [r.to_json() for r in self.reductions],
            "controller_reductions": [
                None if r is None else r.to_json() for r in self.controller_reductions
            ],
            "quasi_static_authority": [a.to_json() for a in self.authority],
            "requirements": self.requirements,
            "all_met": all(r["passed"] for r in self.requirements),
            "synthesis": None
            if not hasattr(self.synthesis, "h2_norms")
            else {
                "objective": self.synthesis.objective,
                "h2_norms_reduced": self.synthesis.h2_norms.tolist(),
                "starts": self.synthesis.starts,
                # False: the spec's damping ratio was out of reach at some design speed and
                # the decay-rate optimum was certified instead (the requirements say by how much)
                "damping_met": bool(getattr(self.synthesis, "damping_met", True)),
                "margins_met": getattr(self.synthesis, "margins_met", None),
            },
            "seconds": self.seconds,
        }


def _design_speeds(spec: DesignSpec, flutter_m_s: float) -> np.ndarray:
    if spec.speeds.speeds_m_s:
        speeds = np.array(sorted(spec.speeds.speeds_m_s), dtype=float)
    else:
        top = spec.speeds.max_flutter_ratio * flutter_m_s
        if top <= spec.speeds.min_m_s:
            raise CaseError(
                f"speeds.max_flutter_ratio = {spec.speeds.max_flutter_ratio}: the top speed "
                f"{top:.1f} m/s is below speeds.min_m_s = {spec.speeds.min_m_s}"
            )
        speeds = np.linspace(spec.speeds.min_m_s, top, spec.speeds.count)
    if spec.structure == "lqg":
        for point in lqg_points(spec):
            if point is None:
                continue
            explicit = point.design_speed(flutter_m_s)
            # a design speed within 2 % of it serves (one model and certificate fewer)
            if not np.any(np.abs(speeds - explicit) <= 0.02 * explicit):
                speeds = np.sort(np.append(speeds, float(explicit)))
    return speeds


def lqg_points(spec: DesignSpec) -> list:
    """The spec's LQG design points (:class:`~aeroservo.design.spec.LQGPoint`), lowest band
    first; a single-point spec as one point, and None for the default point (the design
    speed nearest 0.8 x the open-loop flutter speed)."""
    if spec.lqg_points:
        return list(spec.lqg_points)
    if spec.lqg_speed_m_s is not None:
        return [LQGPoint(speed_m_s=spec.lqg_speed_m_s)]
    if spec.lqg_flutter_ratio is not None:
        return [LQGPoint(flutter_ratio=spec.lqg_flutter_ratio)]
    return [None]


def _trim_kwargs(spec: DesignSpec, alpha_guess: float) -> dict:
    if spec.trim.lift_N is not None:
        return {"trim_lift_N": spec.trim.lift_N, "alpha_rad": alpha_guess}
    return {"alpha_rad": math.radians(spec.trim.alpha_deg)}


def _requirements(spec: DesignSpec, certs, v_f: float, closed_loop=None) -> list[dict]:
    """Pass/fail rows; ``closed_loop = (flutter speed or None, searched to)`` [m/s]."""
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
    if closed_loop is not None:
        speed, searched = closed_loop
        # no closed-loop flutter up to the top of the search: the ratio is at least that
        ratio = (searched if speed is None else speed) / v_f
        rows.append(
            (
                "closed_loop_flutter_ratio"
                + (f" (stable up to {searched:.1f} m/s)" if speed is None else ""),
                req.closed_loop_flutter_ratio,
                ratio,
                lambda m, r: m >= r,
            )
        )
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


def _linear_model(case, spec, v, guess):
    from aeroservo.linear.linearize import linearize

    try:
        return linearize(case, speed_m_s=float(v), **_trim_kwargs(spec, guess))
    except DivergenceError:
        # the trim's second probe is 0.5 deg above the guess, which at high speed can
        # leave the model's range: start 0.5 deg lower (as the flutter sweep does)
        lower = _trim_kwargs(spec, guess - math.radians(0.5))
        return linearize(case, speed_m_s=float(v), **lower)


def _design_models(case, spec, speeds, alpha0, w_f, plant_kwargs, reduce_at, cache, say):
    """Linear models at the design speeds, their flutter-mode references, plants, reductions.

    ``reduce_at``: indices of the speeds whose plants are reduced (the others: None);
    ``cache``: ``{speed: LinearModel}`` reused and filled. Returns ``(models, full plants,
    reduced plants, references, linearise [s], reduce [s])``; the reference of a speed is the
    structural part of the eigenvector nearest ``w_f``.
    """
    models, fulls, reds, refs = [], [], [], []
    alpha_prev, v_prev = None, None
    t_lin = t_red = 0.0
    for i, v in enumerate(speeds):
        guess = alpha0 if alpha_prev is None else alpha_prev * (v_prev / v) ** 2
        ts = time.perf_counter()
        model = cache.get(float(v))
        if model is None:
            model = cache[float(v)] = _linear_model(case, spec, v, guess)
        alpha_prev, v_prev = model.operating_point["alpha_rad"], float(v)
        z, vecs, _ = model.eigen()
        s = np.log(z.astype(complex)) / model.dt_s
        k = int(np.argmin(np.abs(np.abs(s) - w_f)))
        sl = model.structural_slice()
        refs.append((np.arange(sl.start, sl.stop), vecs[sl, k]))
        t_lin += time.perf_counter() - ts
        ts = time.perf_counter()
        full = design_plant(model.system, spec.sensors, speed_m_s=float(v), **plant_kwargs)
        red = reduce_plant(full, hankel_tol=spec.objective.hankel_tol) if i in reduce_at else None
        t_red += time.perf_counter() - ts
        models.append(model)
        fulls.append(full)
        reds.append(red)
        say(
            f"{v:.1f} m/s: {full.system.nstates} states"
            + ("" if red is None else f" -> {red.order} (reduced)")
        )
    return models, fulls, reds, refs, t_lin, t_red


def _open_loop_flutter(case, spec, alpha0):
    from aeroservo.aeroelastic.flutter import flutter_sweep

    if spec.speeds.open_loop_flutter_m_s is not None:
        return spec.speeds.open_loop_flutter_m_s, spec.speeds.open_loop_flutter_frequency_rad_s
    sweep = flutter_sweep(
        case, [60.0, 90.0, 120.0], speed_tol_m_s=1.0, **_trim_kwargs(spec, alpha0)
    )
    if sweep.flutter_speed_m_s is None:
        raise CaseError("no open-loop flutter speed in 60-120 m/s: nothing to suppress here")
    return sweep.flutter_speed_m_s, sweep.flutter_frequency_rad_s


def _lqg_index(point, speeds, v_f) -> int:
    target = 0.8 * v_f if point is None else point.design_speed(v_f)
    return int(np.argmin(np.abs(np.asarray(speeds) - target)))


def _point_plant_kwargs(spec, point, plant_kwargs, speed_m_s):
    """The design plant's arguments at an LQG point: the spec's, with the point's weights."""
    kw = dict(plant_kwargs)
    if point is None:
        return kw
    perf = dict(kw["performance_max"])
    if point.max_tip_twist_deg is not None:
        perf[signals.TIP_TWIST] = math.radians(point.max_tip_twist_deg)
    if point.max_root_bending_moment_N_m is not None:
        perf[signals.ROOT_BENDING_MOMENT] = point.max_root_bending_moment_N_m
    kw["performance_max"] = perf
    if point.gust_length_m is not None:
        kw["gust_length_m"] = point.gust_length_m
        kw["gust_rms_m_s"] = point.gust_rms_m_s
        kw["speed_m_s"] = float(speed_m_s)
    return kw


def _check_modal_modes(case, spec) -> None:
    """Every LQG point's weighted and noise modes are structural modes of the case (1..n_q)."""
    n_q = case.structure.n_bending_modes + case.structure.n_torsion_modes
    for k, point in enumerate(spec.lqg_points or []):
        for name in ("weighted_modes", "noise_modes"):
            modes = getattr(point, name)
            if modes and max(modes) > n_q:
                raise CaseError(
                    f"lqg_points[{k}].{name} = {modes}: the case has {n_q} structural "
                    f"modes (numbers 1..{n_q}, ascending in-vacuo frequency)"
                )


def _modal_weighting(case, point):
    """The point's :class:`~aeroservo.design.plant.ModalWeighting` (None without weighted or
    noise modes): the case's mass-normalised in-vacuo modes by number (1 = lowest)."""
    from aeroservo.design.plant import ModalWeighting
    from aeroservo.structure.modal import build_modal_model

    modes = [] if point is None else point.modal_modes()
    if not modes:
        return None

    def per_mode(listed, value, empty):
        values = dict.fromkeys(modes, empty)
        if listed:
            each = value if isinstance(value, list) else [value] * len(listed)
            values.update(zip(listed, each, strict=True))
        return np.array([values[m] for m in modes], dtype=float)

    modal = build_modal_model(case)
    return ModalWeighting(
        mode_shapes=modal.mode_vectors[:, [m - 1 for m in modes]],
        mass_matrix=modal.mass_matrix,
        energy_J=per_mode(point.weighted_modes, point.modal_energy_J, math.inf),
        noise_energy_J=per_mode(point.noise_modes, point.modal_noise_energy_J, 0.0),
        labels=tuple(f"mode{m}" for m in modes),
    )


def _lqg_law(case, spec, speeds, models, plant_kwargs, v_f, say):
    """One LQG per point on its own reduced plant, carried to continuous time; two or more
    points fly as :class:`~aeroservo.controllers.SpeedBands`. Returns ``(law, LQG results,
    reductions, controller reductions)`` (per point; None: the full compensator)."""
    from aeroservo.controllers import SpeedBands
    from aeroservo.design.lqg import inverse_tustin, lqg_design
    from aeroservo.design.region import damping_disk

    points = lqg_points(spec)
    laws, results, reds, edges, creds = [], [], [], [], []
    for point in points:
        i = _lqg_index(point, speeds, v_f)
        kw = _point_plant_kwargs(spec, point, plant_kwargs, speeds[i])
        kw.setdefault("speed_m_s", float(speeds[i]))
        kw["modal_weighting"] = _modal_weighting(case, point)
        plant = design_plant(models[i].system, spec.sensors, **kw)

        def own(name, default, point=point):
            value = None if point is None else getattr(point, name)
            return default if value is None else value

        red = reduce_plant(plant, hankel_tol=own("hankel_tol", spec.objective.hankel_tol))
        zeta = own("damping_ratio", spec.objective.damping_ratio)
        region = None
        if zeta > 0:
            sigma = own("decay_rate_1_s", spec.objective.decay_rate_1_s)
            region = damping_disk(red.plant.dt_s, sigma, zeta)
        lqg = lqg_design(
            red.plant,
            spec.sensor_noise_rms,
            control_weight=own("control_weight", spec.control_weight),
            input_noise_rms=own("input_noise_rms", spec.lqg_input_noise_rms),
            region=region,
        )
        compensator = lqg.controller
        c_tol, c_order = own("controller_hankel_tol", None), own("controller_order", None)
        if c_tol is not None or c_order is not None:
            # the sensors weighed by their noise rms: the sizes the predictor itself weighs
            # them by (in their units the root bending moment's channel looks 1e3 x smaller)
            cred = reduce_controller(
                *compensator,
                red.plant.dt_s,
                hankel_tol=c_tol,
                order=c_order,
                input_scale=spec.sensor_noise_rms,
            )
            compensator = cred.controller
            say(
                f"LQG at {speeds[i]:.1f} m/s: compensator {cred.full_order} -> {cred.order} "
                f"states (bound {cred.relative_error_bound:.2g} x Hankel norm)"
            )
            creds.append(cred)
        else:
            creds.append(None)
        Ac, Bc, Cc, Dc = inverse_tustin(*compensator, red.plant.dt_s)
        say(f"LQG at {speeds[i]:.1f} m/s: {Ac.shape[0]} compensator states")
        laws.append(StateSpaceController(Ac, Bc, Cc, Dc, tuple(spec.sensors), dt_s=0.0))
        results.append(lqg)
        reds.append(red)
        if point is not None and point.band_edge(v_f) is not None:
            edges.append(point.band_edge(v_f))
    if len(laws) == 1:
        return laws[0], results[0], reds, creds
    designed = [p.design_speed(v_f) for p in points]
    for k, edge in enumerate(edges):
        if not designed[k] < edge <= designed[k + 1]:
            raise CaseError(
                f"lqg_points[{k}]: band edge {edge:g} m/s must lie above its design speed "
                f"{designed[k]:g} m/s and at or below the next point's {designed[k + 1]:g} m/s"
            )
    return SpeedBands(tuple(laws), tuple(edges)), results, reds, creds


def _design_law(spec, speeds, reds, v_f, say):
    """The multi-model synthesis of a fixed-structure law. Returns ``(law, synthesis)``."""
    structure = ControllerStructure(
        tuple(spec.sensors),
        tuple(spec.gain_bounds),
        n_states=spec.order,
        schedule=spec.schedule,
        reference_speed_m_s=float(np.mean(speeds)),
    )
    margins = (
        spec.requirements.gain_margin_db + spec.objective.gain_margin_allowance_db,
        spec.requirements.phase_margin_deg + spec.objective.phase_margin_allowance_deg,
    )
    synthesis = synthesize(
        [r.plant for r in reds],
        structure,
        decay_rate_1_s=spec.objective.decay_rate_1_s,
        damping_ratio=spec.objective.damping_ratio,
        n_starts=spec.objective.n_starts,
        seed=spec.objective.seed,
        margins=margins,
    )
    say(f"synthesis objective {synthesis.objective:.4g}")
    if synthesis.margins_met is False:
        say(
            f"no start meets {margins[0]:g} dB / {margins[1]:g} deg on the reduced loops: the "
            "best objective is certified instead"
        )
    if not synthesis.damping_met:
        say(
            f"damping ratio {spec.objective.damping_ratio:g} out of reach of this structure "
            "at some design speed: the decay-rate optimum is certified instead"
        )
    return _controller(spec, structure, synthesis, speeds), synthesis


#: Structural share above which a closed-loop pole counts as an aeroelastic mode besides the
#: n_q largest (velocity_locus.structural_mode_mask). Measured on luton1991, two-gain loop at
#: 60 m/s: the 7 structural modes have shares 1.6e-3 (100.5 rad/s) .. 6e-2, the loop's two
#: slow real poles 4e-2 and 0.27, the next (aerodynamic) poles 1e-5 and less; the slow poles
#: pushed the 100.5 rad/s mode (zeta 0.016) out of the 7 largest, and "every mode" read
#: 0.030 without this.
_MIN_SHARE = 1e-3


def _certificates(case, law, models, fulls, refs, actuator):
    """The law on each full-order plant, flown as the march flies it."""
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.controllers import close_loop

    certs = []
    for model, full, ref in zip(models, fulls, refs, strict=True):
        labels = list(model.system.state_labels)
        circ = math.pi * model.operating_point["speed_m_s"] * case.geometry.root_chord_m

        def select(zv, V, labels=labels, n_q=model.n_q, circ=circ):
            return structural_mode_mask(zv, V, labels, n_q, circ, min_share=_MIN_SHARE)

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
    return certs


def _closed_loop_boundary(case, spec, law, actuator, speeds, certs, v_f, models):
    """Closed-loop flutter speed on full-order models: bisect between the last stable and the
    first unstable design speed, or sweep above the design speeds up to
    ``closed_loop_max_flutter_ratio x v_f``. Returns ``(speed, frequency, searched_to,
    sweep)``; an unstable first design speed gives ``(that speed, None, it, None)``."""
    from aeroservo.aeroelastic.flutter import flutter_sweep

    top = spec.speeds.closed_loop_max_flutter_ratio * v_f
    stable = [c.spectral_radius < 1.0 for c in certs]
    if not stable[0]:
        return float(speeds[0]), None, float(speeds[0]), None
    if all(stable):
        if top <= speeds[-1]:
            return None, None, float(speeds[-1]), None
        grid, start = np.linspace(speeds[-1], top, 4), len(speeds) - 1
    else:
        start = stable.index(False) - 1
        grid = np.array([speeds[start], speeds[start + 1]])
    trim = _trim_kwargs(spec, models[start].operating_point["alpha_rad"])
    sweep = flutter_sweep(case, grid, speed_tol_m_s=1.0, controller=law, actuator=actuator, **trim)
    if sweep.flutter_speed_m_s is None:
        return None, None, float(grid[-1]), sweep
    return (
        float(sweep.flutter_speed_m_s),
        sweep.flutter_frequency_rad_s,
        float(grid[-1]),
        sweep,
    )


def _closed_loop_stage(case, spec, law, actuator, speeds, certs, v_f, models, say):
    if spec.speeds.closed_loop_max_flutter_ratio <= 0:
        return None, None, None, None
    boundary = _closed_loop_boundary(case, spec, law, actuator, speeds, certs, v_f, models)
    found = boundary[0] is not None
    say(
        "closed-loop flutter "
        + (f"{boundary[0]:.1f} m/s" if found else f"none up to {boundary[2]:.1f} m/s")
    )
    return boundary


def design_controller(case, spec, *, progress=None, linear_models=None) -> DesignResult:
    """Design, then certify on the full-order models (see the module notes).

    Parameters
    ----------
    case : WingCase or str
        Case or preset name / TOML path.
    spec : DesignSpec or str
        Spec or preset name (``velocity-multipoint``, ``lqg-accelerometers``,
        ``static-two-sensor``) / TOML path.
    progress : callable, optional
        ``progress(message)`` after each stage.
    linear_models : dict, optional
        ``{speed [m/s]: LinearModel}`` of this case and trim to reuse (e.g. another design's
        ``DesignResult.linear_models``); missing speeds are linearised and added.

    Returns
    -------
    DesignResult
    """
    from aeroservo.config import load_case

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
    _check_modal_modes(case, spec)
    times = {}
    t0 = time.perf_counter()
    alpha0 = math.radians(2.0) if spec.trim.alpha_deg is None else math.radians(spec.trim.alpha_deg)
    v_f, w_f = _open_loop_flutter(case, spec, alpha0)
    times["open_loop_flutter_s"] = time.perf_counter() - t0
    say(f"open-loop flutter {v_f:.1f} m/s")
    speeds = _design_speeds(spec, v_f)
    mx = math.radians(case.aileron.max_deflection_deg)
    mr = math.radians(case.aileron.max_rate_deg_s)
    actuator = Actuator(max_deflection_rad=mx, max_rate_rad_s=mr)
    perf = {signals.TIP_TWIST: math.radians(spec.objective.max_tip_twist_deg)}
    if spec.objective.max_root_bending_moment_N_m is not None:
        perf[signals.ROOT_BENDING_MOMENT] = spec.objective.max_root_bending_moment_N_m
    plant_kwargs = {
        "performance_max": perf,
        "max_deflection_rad": mx,
        "max_rate_rad_s": mr,
        "gust_intensity_m2_s": spec.objective.gust_intensity_m2_s,
    }
    reduce_at = set() if spec.structure == "lqg" else set(range(len(speeds)))
    cache = {} if linear_models is None else linear_models
    models, fulls, reds, refs, t_lin, t_red = _design_models(
        case, spec, speeds, alpha0, w_f, plant_kwargs, reduce_at, cache, say
    )
    times["linearise_s"], times["reduce_s"] = t_lin, t_red
    t2 = time.perf_counter()
    if spec.structure == "lqg":
        law, synthesis, reds, creds = _lqg_law(case, spec, speeds, models, plant_kwargs, v_f, say)
    else:
        creds = []
        law, synthesis = _design_law(spec, speeds, reds, v_f, say)
    times["synthesis_s"] = time.perf_counter() - t2
    t3 = time.perf_counter()
    certs = _certificates(case, law, models, fulls, refs, actuator)
    times["certificate_s"] = time.perf_counter() - t3
    say("certified on the full-order plants")
    t4 = time.perf_counter()
    boundary = _closed_loop_stage(case, spec, law, actuator, speeds, certs, v_f, models, say)
    times["closed_loop_flutter_s"] = time.perf_counter() - t4
    times["total_s"] = time.perf_counter() - t0
    closed = None if boundary[2] is None else (boundary[0], boundary[2])
    return DesignResult(
        spec=spec,
        open_loop_flutter_speed_m_s=float(v_f),
        design_speeds_m_s=speeds,
        synthesis=synthesis,
        reductions=[r for r in reds if r is not None],
        certificates=certs,
        requirements=_requirements(spec, certs, float(v_f), closed),
        controller=law.to_dict(),
        seconds=times,
        law=law,
        closed_loop_flutter_speed_m_s=boundary[0],
        closed_loop_flutter_frequency_rad_s=boundary[1],
        closed_loop_searched_to_m_s=boundary[2],
        closed_loop_sweep=boundary[3],
        linear_models=cache,
        controller_reductions=creds,
        authority=[
            quasi_static_authority(m.system, float(v)) for m, v in zip(models, speeds, strict=True)
        ],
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
