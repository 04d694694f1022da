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
one case share them. The stages, each a function with a named result, are
:mod:`aeroservo.workflows.stages`'s.

Every core busy (issue 24 items 3, 4): with ``executor`` (an
:class:`aeroservo.sweeps.ExecutorOptions`, opened once for the whole design) the flutter
searches' speeds, the design speeds' linear models and plants, their reductions, the IPOPT
starts and the certificates each run as tasks on the workers (the stages' module notes say
what equals the serial run bit for bit). With a work folder every linear model and every
finished IPOPT start is kept as it arrives, so a client killed mid-stage loses only what was
still running (a rerun with the same folder takes the rest); a worker killed mid-task loses
only its task (the scheduler runs it again).

Warm start (issue 24 item 3): a design with a work folder writes ``warm_start.json`` there
(the synthesised fixed-structure law in SI units: its gains at the design speeds, or the
compensator's matrices). A later design in that folder whose spec changed (so nothing else
is resumed) and whose structure reads the same sensors (and, dynamic, the same order) starts
IPOPT from that law first (:func:`warm_theta`: refitted to the new bounds and schedule), then
the seeded samples; the notes say whether it met the decay rate and was used.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pickle
import time
from pathlib import Path

import numpy as np

from aeroservo.aero.gusts import design_gust_velocity_m_s
from aeroservo.design.authority import (
    QUASI_STATIC_GRADIENT_M,
    authority_notes,
    case_authority,
    design_verdict,
    explain_shortfalls,
    quasi_static_authority,
)
from aeroservo.design.spec import DesignSpec, load_spec
from aeroservo.errors import AeroservoError, CaseError
from aeroservo.fileio import atomic_write
from aeroservo.workflows.envelope import check_feasible, cut_speeds, speed_limit, wing_estimate
from aeroservo.workflows.lqg_points import check_modal_modes, natural_gains, resolve_auto_points
from aeroservo.workflows.stages import (
    certify_law,
    closed_loop_flutter,
    design_plants,
    design_speeds,
    gust_requirement_rows,
    open_executor,
    open_loop_flutter,
    predict_design_gust_loads,
    reduce_design_plants,
    requirement_rows,
    synthesize_law,
)

__all__ = [
    "DesignResult",
    "design_controller",
    "resolve_relative_synthesis",
    "warm_record",
    "warm_theta",
]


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
    surface_authority : list of SurfaceAuthority
        Per design speed, what every surface of the wing can do together against a slow
        gust: the twist-neutral combination and its root-bending-moment cut within the
        limits at the 107 m design gust (:func:`aeroservo.design.authority.surface_authority`;
        found after the linear models, before the synthesis; a note for several surfaces).
    controller_reductions : list
        LQG: per point, its :class:`~aeroservo.design.reduce.ControllerReduction` (the
        point's ``controller_hankel_tol`` / ``controller_order``), or None (full compensator).
    notes : tuple of str
        What the synthesis settled for and the compensators' orders (for a log), after the
        envelope's notes.
    estimate : WingEstimate or None
        The wing's p-k flutter and divergence estimates (:mod:`aeroservo.workflows.envelope`).
    speed_limit_m_s : float or None
        The divergence-bounded limit no design, verification or closed-loop speed exceeds
        [m/s] (``speeds.max_divergence_ratio`` x the divergence speed); None: no divergence.
    verification_speeds_m_s : tuple of float
        The spec's verification speeds at this wing's flutter speed, cut at the limit [m/s].
    envelope_notes : tuple of str
        The trim flown, the estimate and every speed cut (said in the output and the report).
    verdict : str
        ``PASS``, or ``FAIL (names)`` and one line per failed requirement saying why, as far
        as the aileron's modal authority and phase tell
        (:func:`aeroservo.design.authority.design_verdict`); the synthesis's own row (IPOPT
        converged) is among ``requirements`` for a fixed structure, and with ``[gust_loads]``
        every check of ``gust_loads`` (``gust loads at V m/s: ...``).
    gust_loads : list of GustLoadPrediction
        A spec with ``[gust_loads]``: the linear prediction of the CS 25.341 gust loads of
        the law on the full-order model at each design speed of the gust band
        (:func:`aeroservo.workflows.stages.predict_design_gust_loads`); JSON ``gust_loads``.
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
    surface_authority: list = dataclasses.field(default_factory=list)
    controller_reductions: list = dataclasses.field(default_factory=list)
    notes: tuple = ()
    estimate: object = None
    speed_limit_m_s: float | None = None
    verification_speeds_m_s: tuple = ()
    envelope_notes: tuple = ()
    verdict: str = ""
    gust_loads: list = dataclasses.field(default_factory=list)

    def authority_at(self, speed_m_s: float, rtol: float = 0.02):
        """The :class:`~aeroservo.design.authority.QuasiStaticAuthority` of the design speed
        within ``rtol`` of ``speed_m_s`` [m/s], or None.

        Examples
        --------
        >>> result.authority_at(74.0).twist_ratio(0.2)  # doctest: +SKIP

        (A design result: tests/verify's clearance tests read it; the authority itself on a
        toy model: :func:`aeroservo.design.authority.quasi_static_authority`.)
        """
        for a in self.authority:
            if abs(a.speed_m_s - speed_m_s) <= rtol * speed_m_s:
                return a
        return None

    def file_record(self) -> dict:
        """The ``design`` entry of the controller file: the spec and the headline numbers.

        Examples
        --------
        >>> sorted(result.file_record())  # doctest: +SKIP
        ['results', 'spec']

        (Written by ``aeroservo design --out``: tests/cli/test_demo.py reads the file.)
        """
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
            "open_loop_flutter_speed_m_s",
            "verification_speeds_m_s",
            "speed_limit_m_s",
            "envelope_notes",
        )
        if self.gust_loads:  # the linear gust-load prediction (a spec with [gust_loads])
            keys = (*keys, "gust_loads")
        return {"spec": self.spec.model_dump(), "results": {k: payload[k] for k in keys}}

    def to_json(self) -> dict:
        """The result as JSON-compatible data (what ``aeroservo design --json`` prints).

        Examples
        --------
        >>> result.to_json()["closed_loop_flutter_speed_m_s"]  # doctest: +SKIP

        (Checked against the result's fields by tests/design/test_workflow.py.)
        """
        certs = self.certificates
        return {
            "structure": self.spec.structure,
            "gains": self.controller.get("gains"),
            "statespace": self.controller.get("statespace"),
            "gain_schedule": self.controller.get("gain_schedule"),
            "bands": self.controller.get("bands"),
            "design_speeds_m_s": self.design_speeds_m_s.tolist(),
            "open_loop_flutter_speed_m_s": self.open_loop_flutter_speed_m_s,
            "verification_speeds_m_s": list(self.verification_speeds_m_s),
            "speed_limit_m_s": self.speed_limit_m_s,
            "divergence_speed_m_s": None
            if self.estimate is None
            else self.estimate.divergence_speed_m_s,
            "wing_estimate": None if self.estimate is None else dataclasses.asdict(self.estimate),
            "envelope_notes": list(self.envelope_notes),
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
            "surface_authority": [a.to_json() for a in self.surface_authority],
            "gust_loads": [p.to_json() for p in self.gust_loads],
            "requirements": self.requirements,
            "all_met": all(r["passed"] for r in self.requirements),
            "verdict": self.verdict,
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
                # IPOPT's status, iterations and constraint violation at the kept start
                "solver": getattr(self.synthesis, "solver", None),
            },
            "seconds": self.seconds,
        }


def resolve_relative_synthesis(case, spec: DesignSpec, flutter_rad_s: float, q_static):
    """The spec with its wing-relative synthesis amounts made absolute on this wing.

    - ``objective.decay_rate_flutter_ratio``: the decay rate ``sigma = r omega_F`` [1/s],
      ``omega_F`` the open-loop flutter frequency: ``r`` is the damping ratio the decay rate
      asks of the flutter branch (0.6 1/s at 19.2 rad/s on the thesis wing: r = 0.03125, its
      flutter-branch requirement 0.03 and a little);
    - a fixed structure's ``gain_bound_ratios``: ``gain_bounds = r_j g_j``, ``g_j`` the
      sensor's natural gain (:func:`aeroservo.workflows.lqg_points.natural_gains`: the
      aileron's limit over the sensor's natural scale).

    Absolute values stay as given.

    Parameters
    ----------
    case : WingCase
    spec : DesignSpec
    flutter_rad_s : float
        The open-loop flutter frequency [rad/s].
    q_static : array_like, shape (n_q,)
        The trimmed static coordinates the bending sensors' scale is taken at (the chain:
        the design model nearest the open-loop flutter speed).

    Returns
    -------
    spec : DesignSpec
        No ratio left.
    notes : list of str
        One line per resolved amount.

    Examples
    --------
    >>> import aeroservo as asv
    >>> from aeroservo.workflows.design import resolve_relative_synthesis
    >>> spec = asv.design.spec.parse_spec({
    ...     "structure": "static-output", "sensors": ["twist_rate_rad_s"],
    ...     "gain_bound_ratios": [0.64], "objective": {"decay_rate_flutter_ratio": 0.03125}})
    >>> resolved, notes = resolve_relative_synthesis(
    ...     asv.load_case("luton1991"), spec, 19.2, [0.0] * 7)
    >>> resolved.gain_bounds, resolved.objective.decay_rate_1_s   # 0.64 x 15 / (1 x 19.2)
    ([0.5], 0.6)
    """
    from aeroservo.structure.modal import build_modal_model

    notes, update = [], {}
    ratio = spec.objective.decay_rate_flutter_ratio
    if ratio is not None:
        if flutter_rad_s is None or not math.isfinite(flutter_rad_s) or flutter_rad_s <= 0:
            raise CaseError(
                f"objective.decay_rate_flutter_ratio = {ratio:g}: the open-loop flutter frequency "
                f"is {flutter_rad_s}; give speeds.open_loop_flutter_frequency_rad_s or "
                "objective.decay_rate_1_s"
            )
        sigma = ratio * float(flutter_rad_s)
        update["objective"] = spec.objective.model_copy(
            update={"decay_rate_1_s": sigma, "decay_rate_flutter_ratio": None}
        )
        notes.append(
            f"decay rate {sigma:.4g} 1/s ({ratio:g} x the flutter frequency "
            f"{float(flutter_rad_s):.4g} rad/s)"
        )
    ratios = getattr(spec, "gain_bound_ratios", None)
    if ratios is not None:
        theta_rad = math.radians(spec.objective.max_tip_twist_deg)
        gains = natural_gains(
            build_modal_model(case), spec.sensors, q_static, flutter_rad_s, theta_rad
        )
        bounds = [float(r * g) for r, g in zip(ratios, gains, strict=True)]
        update["gain_bounds"], update["gain_bound_ratios"] = bounds, None
        notes.append(
            "gain bounds "
            + ", ".join(
                f"{name} {b:.4g} ({r:g} x {g:.4g})"
                for name, b, r, g in zip(spec.sensors, bounds, ratios, gains, strict=True)
            )
        )
    return (spec.model_copy(update=update) if update else spec), notes


#: The warm start's file in a work folder (:func:`warm_record`).
WARM_START = "warm_start.json"


def warm_record(structure, theta, speeds_m_s) -> dict:
    """A fixed-structure law in SI units, what a later design starts from (:func:`warm_theta`).

    Parameters
    ----------
    structure : ControllerStructure
    theta : array_like
        Its scaled parameters.
    speeds_m_s : array_like
        The design speeds [m/s] (a static law's gains are recorded there).

    Returns
    -------
    dict
        ``sensors``, ``n_states``; static: ``speeds_m_s`` and ``gains`` (one row per speed,
        aileron rad per sensor unit); dynamic: ``A``, ``B``, ``C``, ``D`` (continuous, SI).

    Examples
    --------
    >>> from aeroservo.design.output_feedback import ControllerStructure
    >>> from aeroservo.workflows.design import warm_record
    >>> two = ControllerStructure(("bending_velocity_m_s", "twist_rate_rad_s"), (0.2, 0.5),
    ...                           schedule="linear", reference_speed_m_s=100.0)
    >>> gains = warm_record(two, [1.0, -1.0, 0.5, 0.0], [50.0, 150.0])["gains"]
    >>> [[round(g, 12) for g in row] for row in gains]  # (theta_0 + v theta_1) x bounds
    [[0.15, -0.5], [0.25, -0.5]]
    """
    theta = np.asarray(theta, dtype=float)
    out = {"sensors": list(structure.sensors), "n_states": int(structure.n_states)}
    if structure.n_inputs > 1:  # a law on several surfaces: one gain row per surface
        out["n_inputs"] = int(structure.n_inputs)
    if structure.n_states:
        Ac, Bc, Cc, Dc = structure.continuous(theta)
        return {**out, "A": Ac.tolist(), "B": Bc.tolist(), "C": Cc.tolist(), "D": Dc.tolist()}
    coeffs = structure.gains_si(theta)
    speeds = [float(v) for v in speeds_m_s]
    gains = [np.tensordot(structure.basis(v), coeffs, 1).tolist() for v in speeds]
    return {**out, "speeds_m_s": speeds, "gains": gains}


def warm_theta(record: dict, structure, speeds_m_s):
    """The scaled parameters of ``structure`` closest to the law ``record``
    (:func:`warm_record`), clipped to the box; None when the structure reads other sensors
    or has another order.

    A static law's gains are interpolated linearly in speed to ``speeds_m_s`` (held beyond
    the recorded speeds) and the new schedule fitted by least squares; a compensator's
    matrices are divided by the new scales.

    Examples
    --------
    >>> from aeroservo.design.output_feedback import ControllerStructure
    >>> from aeroservo.workflows.design import warm_record, warm_theta
    >>> old = ControllerStructure(("twist_rate_rad_s",), (0.5,), schedule="linear",
    ...                           reference_speed_m_s=100.0)
    >>> record = warm_record(old, [0.4, 0.2], [60.0, 140.0])
    >>> new = ControllerStructure(("twist_rate_rad_s",), (0.25,), schedule="linear",
    ...                           reference_speed_m_s=80.0)
    >>> [round(float(t), 12) for t in warm_theta(record, new, [60.0, 100.0, 140.0])]
    [0.72, 0.32]

    (The old law is 0.16 at 60 m/s and 0.24 at 140 m/s; over the bound 0.25 that is 0.64
    and 0.96 at ``v`` = -0.25 and 0.75 of the new reference 80 m/s: 0.72 + 0.32 v.)
    >>> warm_theta(record, ControllerStructure(("bending_velocity_m_s",), (0.2,)), [60.0])
    """
    if list(record.get("sensors", ())) != list(structure.sensors):
        return None
    if int(record.get("n_states", -1)) != structure.n_states:
        return None
    if int(record.get("n_inputs", 1)) != structure.n_inputs:
        return None
    bounds = np.asarray(structure.gain_bounds, dtype=float)
    if structure.n_states:
        w = structure.pole_bound_rad_s
        parts = [
            np.asarray(record["A"], dtype=float) / w,
            np.asarray(record["B"], dtype=float) / (w * bounds)[None, :],
            np.asarray(record["C"], dtype=float),
            np.asarray(record["D"], dtype=float) / bounds[None, :],
        ]
        theta = np.concatenate([p.ravel() for p in parts])
    else:
        known = np.asarray(record["speeds_m_s"], dtype=float)
        table = np.asarray(record["gains"], dtype=float)
        table = table.reshape(table.shape[0], -1)  # several surfaces: rows one after another
        bounds = np.tile(bounds, structure.n_inputs)
        speeds = np.asarray(speeds_m_s, dtype=float)
        K = np.column_stack([np.interp(speeds, known, table[:, j]) for j in range(table.shape[1])])
        Phi = np.array([structure.basis(float(v)) for v in speeds])
        T = np.linalg.lstsq(Phi, K / bounds[None, :], rcond=None)[0]
        theta = T.ravel()
    if theta.size != structure.n_params or not np.all(np.isfinite(theta)):
        return None
    return np.clip(theta, -1.0, 1.0)


class _Warm:
    """The warm start a work folder offers (:data:`WARM_START`), and what became of it."""

    def __init__(self, folder):
        self.path = None if folder is None else Path(folder) / WARM_START
        self.record, self.theta = None, None
        if self.path is not None and self.path.is_file():
            try:
                self.record = json.loads(self.path.read_text())
            except ValueError:
                self.record = None

    def theta_for(self, structure, speeds_m_s):
        """The start for ``structure`` (:func:`warm_theta`), remembered for the note."""
        if self.record is None:
            return None
        self.theta = warm_theta(self.record, structure, speeds_m_s)
        return self.theta

    def keep(self, synthesis, speeds_m_s) -> None:
        """Write the synthesised fixed-structure law as the folder's next warm start."""
        result = synthesis.result
        if self.path is None or not hasattr(result, "structure"):
            return
        if not np.all(np.isfinite(np.asarray(result.theta, dtype=float))):
            return
        text = json.dumps(warm_record(result.structure, result.theta, speeds_m_s), indent=1)
        atomic_write(self.path, lambda tmp: tmp.write_text(text))

    def note(self, synthesis) -> tuple:
        """What the warm start did (one sentence), or nothing when none was offered."""
        if self.theta is None:
            return ()
        starts = getattr(synthesis.result, "starts", None) or []
        used = bool(starts) and np.allclose(starts[0].get("theta0", []), self.theta)
        where = f"warm start from {self.path}"
        if used:
            return (f"{where}: the previous law was IPOPT's first start",)
        return (f"{where}: the previous law misses the decay rate here, not used",)


def _load_point(plants, flutter_m_s: float):
    """The trimmed static coordinates of the design model nearest the flutter speed."""
    speeds = np.asarray(plants.speeds_m_s, dtype=float)
    i = int(np.argmin(np.abs(speeds - float(flutter_m_s))))
    return plants.models[i].operating_point["q_static"]


@dataclasses.dataclass(frozen=True)
class _Feasible:
    estimate: object
    limit_m_s: float | None
    notes: tuple
    seconds: float


def _envelope(case, spec) -> _Feasible:
    """The checks that cost seconds, before any stage that costs minutes."""
    t0 = time.perf_counter()
    check_modal_modes(case, spec)
    known = spec.speeds.open_loop_flutter_m_s is not None
    estimate = wing_estimate(case, flutter=not known)
    check_feasible(case, spec, estimate, flutter_m_s=spec.speeds.open_loop_flutter_m_s)
    limit = speed_limit(spec, estimate.divergence_speed_m_s)
    notes = (f"trim: {spec.trim.describe()}", estimate.describe())
    if limit is not None:
        notes = (
            *notes,
            f"envelope: every speed at or below {limit:.1f} m/s "
            f"({spec.speeds.max_divergence_ratio:g} x divergence)",
        )
    return _Feasible(estimate, limit, notes, time.perf_counter() - t0)


class _KeptStarts:
    """The work folder's finished IPOPT starts as a mapping ``{index: result}``
    (``start_<index>`` entries: kept as each arrives, read by a rerun)."""

    def __init__(self, store):
        self.store = store

    def get(self, index: int):
        return self.store.load(f"start_{index}")

    def __setitem__(self, index: int, result) -> None:
        self.store.save(f"start_{index}", result)


class _Stages:
    """The stage now running (an error names it) and the store that keeps what each made."""

    def __init__(self, store):
        self.store = store
        self.stage = "feasibility"
        #: the open executor session the stages share (None: serial)
        self.executor = None
        #: the work folder's warm start (:class:`_Warm`)
        self.warm = _Warm(None)

    def kept_or(self, name: str, make):
        """The store's entry ``name``, else ``make()`` (kept when it can be pickled)."""
        value = None if self.store is None else self.store.load(name)
        if value is None:
            value = make()
            if self.store is not None:
                try:
                    self.store.save(name, value)
                except (pickle.PicklingError, TypeError, AttributeError):
                    pass  # not picklable: a rerun makes it again
        return value

    def models(self, linear_models, progress):
        """The linear-model cache (the given one, plus the store's) and a progress callback
        that keeps each new model as it is made."""
        cache = {} if linear_models is None else linear_models
        store = self.store
        if store is None:
            return cache, progress
        for name in store.kept:
            if name.startswith("model_"):
                cache.setdefault(float(name[len("model_") :]), store.load(name))
        saved = {k for k in cache}

        def keep(stage, done, total):
            if stage == "linear models":
                for v in [v for v in cache if v not in saved]:
                    store.save(f"model_{v!r}", cache[v])
                    saved.add(v)
            if progress is not None:
                progress(stage, done, total)

        return cache, keep


def _named(exc: AeroservoError, stage: str, store) -> AeroservoError:
    """``exc`` with its message led by the stage (and, with a store, what is kept)."""
    text = str(exc)
    message = text if text.startswith(stage) else f"{stage}: {text}"
    if store is not None:
        message += (
            f" [kept in {store.folder}: {', '.join(store.kept) or 'nothing yet'}; "
            "a rerun with the same work folder resumes]"
        )
    try:
        return type(exc)(message)
    except TypeError:
        return CaseError(message)


def design_controller(
    case, spec, *, progress=None, linear_models=None, work_dir=None, executor=None
) -> DesignResult:
    """Design, then certify on the full-order models (see the module notes).

    The checks that cost seconds run first (:func:`aeroservo.workflows.envelope.
    check_feasible`); every speed stays under the divergence-bounded limit and each cut is
    said (``envelope_notes``); an error is led by the stage that raised it.

    Parameters
    ----------
    case : WingCase or str
        Case or preset name / TOML path.
    spec : DesignSpec or str
        Spec (a model of :mod:`aeroservo.design.spec`) or preset name
        (``velocity-multipoint``, ``lqg-accelerometers``, ``static-two-sensor``) / TOML path.
    progress : callable, optional
        ``progress(stage, done, total)`` within each stage (``"open-loop flutter"``,
        ``"linear models"``, ``"reduction"``, ``"synthesis"``, ``"certificate"``,
        ``"closed-loop flutter"``).
    linear_models : dict, optional
        ``{speed [m/s]: LinearModel}`` of this case and trim to reuse (e.g. another design's
        ``DesignResult.linear_models``); missing speeds are linearised and added.
    work_dir : path-like, optional
        Keep what each stage makes there (:class:`aeroservo.workflows.store.DesignStore`:
        the open-loop point, each linear model, the law, ``law.json``, and ``failed.json``
        when a stage fails); a rerun with the same folder, case and spec resumes, and a
        design with another spec starts IPOPT from the folder's last law (the module notes).
    executor : aeroservo.sweeps.ExecutorOptions, optional
        Where the independent pieces run (the module notes): None or ``workers=0``
        serially in this process; ``workers=N`` a local dask cluster of N processes,
        opened once for the whole design (``aeroservo design --workers N``).

    Returns
    -------
    DesignResult

    Examples
    --------
    >>> import aeroservo as asv
    >>> result = asv.design_controller("luton1991", "velocity-multipoint")  # doctest: +SKIP
    >>> [r["passed"] for r in result.requirements]  # doctest: +SKIP
    [True, True, True, True, True, True]

    (A design takes minutes: run by tests/design/test_workflow.py on the coarse wing, and
    resumed from its work folder by tests/design/test_envelope_resume.py.)
    """
    from aeroservo.config import load_case
    from aeroservo.workflows.store import DesignStore

    if isinstance(case, str):
        case = load_case(case)
    if not isinstance(spec, DesignSpec):
        spec = load_spec(spec)
    spec = spec.model_copy(update={"trim": spec.trim.for_case(case)})
    run = _Stages(None if work_dir is None else DesignStore(work_dir, case, spec))
    run.warm = _Warm(work_dir)
    try:
        with open_executor(executor) as session:
            run.executor = session
            result = _design(case, spec, run, progress, linear_models)
    except AeroservoError as exc:
        if run.store is not None:
            run.store.fail(run.stage, exc)
        raise _named(exc, run.stage, run.store) from exc
    if run.store is not None:
        run.store.clear_failure()
    return result


def _design(case, spec, run: _Stages, progress, linear_models) -> DesignResult:
    """The stages in order (``run.stage`` names the one running)."""
    t0 = time.perf_counter()
    envelope = _envelope(case, spec)
    run.stage = "open-loop flutter"
    open_loop = run.kept_or(
        "open_loop",
        lambda: open_loop_flutter(
            case, spec, progress=progress, estimate=envelope.estimate, executor=run.executor
        ),
    )
    run.stage = "design speeds"
    speeds = design_speeds(spec, open_loop, limit_m_s=envelope.limit_m_s)
    verify_speeds, verify_cut = cut_speeds(
        spec.verification_speeds(open_loop.speed_m_s),
        envelope.limit_m_s,
        "verification speeds",
        "verification_speeds_m_s / verification_flutter_ratios",
    )
    if not verify_speeds:  # every one past the limit: verify at the limit itself
        verify_speeds = [envelope.limit_m_s]
        verify_cut += f"; verified at the limit {envelope.limit_m_s:.1f} m/s instead"
    run.stage = "linear models"
    cache, say = run.models(linear_models, progress)
    plants = design_plants(
        case, spec, speeds, open_loop, linear_models=cache, progress=say, executor=run.executor
    )
    gust_m_s = design_gust_velocity_m_s(QUASI_STATIC_GRADIENT_M, case.flight.air_density_kg_m3)
    several = case_authority(case, plants.models, plants.speeds_m_s, design_gust_m_s=gust_m_s)
    run.stage = "reduction"
    reductions = run.kept_or(  # kept: Goland's 8 Krylov reductions took 402 s of a rerun
        "reductions",
        lambda: reduce_design_plants(spec, plants, progress=progress, executor=run.executor),
    )
    run.stage = "synthesis"
    spec, auto_points = resolve_auto_points(case, spec, plants, open_loop)
    spec, relative = resolve_relative_synthesis(
        case, spec, open_loop.frequency_rad_s, _load_point(plants, open_loop.speed_m_s)
    )
    synthesis = _synthesis(run, case, spec, plants, reductions, open_loop, progress)
    run.stage = "certificate"
    certification = certify_law(
        case, synthesis.law, plants, progress=progress, executor=run.executor
    )
    run.stage = "closed-loop flutter"
    closed = closed_loop_flutter(
        case,
        spec,
        synthesis.law,
        plants,
        certification,
        open_loop,
        progress=progress,
        limit_m_s=envelope.limit_m_s,
        executor=run.executor,
    )
    run.stage = "gust loads"
    gust = predict_design_gust_loads(
        case, spec, synthesis.law, plants, open_loop, progress=progress
    )
    run.stage = "requirements"
    cuts = [c for c in (*speeds.cuts, verify_cut, closed.cut) if c]
    envelope_notes = (*envelope.notes, *cuts)
    if run.store is not None and run.store.resumed:
        envelope_notes = (
            *envelope_notes,
            f"resumed from {run.store.folder}: {', '.join(run.store.resumed)}",
        )
    rows = requirement_rows(spec, certification, open_loop, closed)
    if hasattr(synthesis.result, "requirement_row"):  # fixed structures: IPOPT's own status
        rows.append(synthesis.result.requirement_row())
    rows += gust_requirement_rows(gust)
    bounds = getattr(spec, "gain_bounds", None)
    reasons = explain_shortfalls(rows, certification.certificates, plants.plants, bounds)
    stages = (envelope, open_loop, plants, reductions, synthesis, certification, closed, gust)
    times = _stage_seconds(stages, time.perf_counter() - t0)
    return DesignResult(
        spec=spec,
        open_loop_flutter_speed_m_s=float(open_loop.speed_m_s),
        design_speeds_m_s=speeds.speeds_m_s,
        synthesis=synthesis.result,
        reductions=list(synthesis.reductions),
        certificates=certification.certificates,
        requirements=rows,
        controller=synthesis.law.to_dict(),
        seconds=times,
        law=synthesis.law,
        closed_loop_flutter_speed_m_s=closed.speed_m_s,
        closed_loop_flutter_frequency_rad_s=closed.frequency_rad_s,
        closed_loop_searched_to_m_s=closed.searched_to_m_s,
        closed_loop_sweep=closed.sweep,
        linear_models=plants.linear_models,
        controller_reductions=list(synthesis.controller_reductions),
        notes=(
            *envelope_notes,
            *authority_notes(several),
            *_damping_bound_notes(certification.certificates),
            *auto_points,
            *relative,
            *run.warm.note(synthesis),
            *synthesis.notes,
        ),
        estimate=envelope.estimate,
        speed_limit_m_s=envelope.limit_m_s,
        verification_speeds_m_s=tuple(verify_speeds),
        envelope_notes=envelope_notes,
        verdict=design_verdict(rows, reasons),
        authority=[
            quasi_static_authority(m.system, float(v))
            for m, v in zip(plants.models, plants.speeds_m_s, strict=True)
        ],
        surface_authority=several,
        gust_loads=list(gust.predictions),
    )


def _stage_seconds(stages, total_s: float) -> dict:
    """The stages' wall times [s] (``gust_loads_s`` only when the gust loads were predicted)."""
    names = (
        "feasibility_s",
        "open_loop_flutter_s",
        "linearise_s",
        "reduce_s",
        "synthesis_s",
        "certificate_s",
        "closed_loop_flutter_s",
        "gust_loads_s",
    )
    times = {n: st.seconds for n, st in zip(names, stages, strict=True)}
    if not stages[-1].predictions:
        del times["gust_loads_s"]
    return {**times, "total_s": total_s}


def _damping_bound_notes(certificates) -> tuple:
    """A note naming the design speeds whose least damping is a certified lower bound, not an
    eigenvalue's (loops too large for a dense solve: ``Certificate.min_damping_exact``)."""
    bound = [c for c in certificates if not getattr(c, "min_damping_exact", True)]
    if not bound:
        return ()
    at = ", ".join(
        f"{c.speed_m_s:.1f} m/s (>= {c.min_damping_ratio:.4g}; least found "
        f"{c.least_found_damping_ratio:.4g})"
        for c in bound
    )
    return (
        "min_damping_ratio is a certified lower bound at "
        f"{at}: the loops are too large for a dense eigen-decomposition, so their modes were "
        "chosen among the eigenvalues outside a proven circle and the requirement is judged "
        "on the bound",
    )


def _synthesis(run: _Stages, case, spec, plants, reductions, open_loop, progress):
    """The synthesis stage: kept or run (on the executor, from the folder's warm start and
    finished starts), then kept as the law and the next warm start."""
    synthesis = run.kept_or(
        "synthesis",
        lambda: synthesize_law(
            case,
            spec,
            plants,
            reductions,
            open_loop,
            progress=progress,
            executor=run.executor,
            initial_theta=run.warm.theta_for,
            kept_starts=None if run.store is None else _KeptStarts(run.store),
        ),
    )
    if run.store is not None:
        _keep_law(run.store, case, synthesis.law)
        run.warm.keep(synthesis, plants.speeds_m_s)
    return synthesis


def _keep_law(store, case, law) -> None:
    """The law so far as a controller file a user can read (``law.json``)."""
    from aeroservo.config import case_to_toml
    from aeroservo.controllers import save_controller

    save_controller(store.folder / "law.json", law, case=case_to_toml(case))
