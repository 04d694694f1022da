r"""Monte Carlo clearance of a controller over declared parametric uncertainty.

:func:`monte_carlo_clearance` draws samples of an :class:`UncertaintyDeclaration`
(:mod:`aeroservo.verify.uncertainty`), and for each one builds a model builder
``model_at(speed_m_s)`` of the perturbed wing (:class:`PerturbedModels`) and runs a
clearance check ``check(case, controller, model_at, actuator=, extra_delay_steps=,
requirements=)``. The default check, :func:`certify_at_speeds`, is the full-order certificate
(:func:`aeroservo.design.certificate.certify`) at the speeds given (design points, band edges,
the top speed): closed loop stable (eigenvalues and Nyquist count agree), every aeroelastic
mode's damping, the gain and phase margins at the actuator against the requirements
(:class:`aeroservo.design.spec.Requirements`). Any callable of the same signature that returns
an object with ``passed``, ``failures``, ``values`` and ``score`` (e.g. an envelope
certificate over a speed range) can be passed as ``check=``.

What a sample costs. A sample that varies only the structure and the air density reuses the
nominal model's aerodynamics (:func:`aeroservo.linear.perturbed.reassemble`): a structural
re-assembly per speed, not a linearisation; the nominal aerodynamics are linearised once per
speed and per worker process and kept (:class:`NominalAero`; with ``work_dir`` also as files
in its ``nominal/`` folder, so the workers and the reruns share them: a speed one process
linearised is read back by the others). The loop parameters (actuator
lag, delays) change the loop, not the wing model. ``reuse=False`` re-linearises every
perturbed case instead (its own trim and step): the reference for the speed-up.

The loop's extra delays: the actuator's and the sensors' extra steps add up to one delay of
the single loop (``z^-n`` commutes with a single-input loop's other blocks, so where it sits
changes neither the closed-loop eigenvalues nor the margins at the actuator); they are put in
front of the controller's inputs (:func:`delayed_realisation`).

Execution: the samples are pure tasks on :func:`aeroservo.sweeps.run_tasks`'s executor
(serial, local dask workers, a running scheduler); a killed worker loses only its running
sample (dask reruns it). With ``work_dir`` every result is written there as it arrives
(one JSON file per sample, atomically), and a rerun with the same inputs computes only the
missing samples.

Worst case: from the ``worst_case_starts`` samples of lowest score, a bounded Nelder-Mead
search over the declared box (continuous parameters, in box-normalised coordinates; the
whole-step delays held at the start's values) minimises the score, each start a task on the
same executor. The score is the smallest normalised excess over the requirements,
``min_r (measured_r - required_r) / |required_r|`` (negative: a requirement not met).

The cleared fraction's 95 % confidence interval is Wilson's score interval.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import hashlib
import json
import math
import time
import tomllib
from pathlib import Path

import numpy as np

from aeroservo import signals
from aeroservo.errors import CaseError
from aeroservo.fileio import atomic_write
from aeroservo.verify.surfaces import primary_surface
from aeroservo.verify.uncertainty import (
    INTEGER_PARAMETERS,
    STRUCTURAL_PARAMETERS,
    UncertaintyDeclaration,
    perturbed_case,
)

__all__ = [
    "ENVELOPE_VALUES",
    "REQUIREMENTS",
    "MonteCarloClearance",
    "NominalAero",
    "PerturbedModels",
    "SampleCheck",
    "certify_at_speeds",
    "certify_envelope_sample",
    "delayed_realisation",
    "monte_carlo_clearance",
    "requirement_excess",
    "requirement_score",
    "run_sample",
    "run_worst_case_start",
    "wilson_interval",
]

#: The requirements the default check scores, in the order a failure is named.
REQUIREMENTS = ("stable", "min_damping_ratio", "gain_margin_db", "phase_margin_deg")
#: The envelope check's further scored values (:func:`certify_envelope_sample`).
ENVELOPE_VALUES = (
    "sensor_gain_margin_db",
    "sensor_phase_margin_deg",
    "delay_margin_steps",
    "sensitivity_peak_db",
    "multiloop_disk_margin_db",
)
#: 95 % two-sided normal quantile (Wilson's interval).
Z_95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson's score interval of a binomial proportion ``k / n``.

    Examples
    --------
    >>> from aeroservo.verify.monte_carlo import wilson_interval
    >>> [round(x, 4) for x in wilson_interval(8, 10)]
    [0.4902, 0.9433]
    """
    if n <= 0:
        return (math.nan, math.nan)
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclasses.dataclass(frozen=True)
class SampleCheck:
    """One sample's clearance (each field documented where it is declared)."""

    #: Every requirement met.
    passed: bool
    #: The requirements not met (names of :data:`REQUIREMENTS`), or the model's error.
    failures: tuple
    #: Measured worst value per requirement (``stable``: the largest spectral radius).
    values: dict
    #: Where each worst value occurs [m/s].
    worst_speeds_m_s: dict
    #: :func:`requirement_score`.
    score: float
    #: The speeds certified, increasing [m/s].
    points_m_s: tuple = ()

    def to_json(self) -> dict:
        """JSON-compatible numbers (non-finite values as strings)."""
        return {
            "passed": self.passed,
            "failures": list(self.failures),
            "values": {k: _num(v) for k, v in self.values.items()},
            "worst_speeds_m_s": dict(self.worst_speeds_m_s),
            "score": _num(self.score),
            "points_m_s": [float(v) for v in self.points_m_s],
        }


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else str(x)


def _required(requirements) -> dict:
    """``{value name: (required, sense)}``: ``sense`` +1 a lower bound, -1 an upper bound."""
    gain, phase = float(requirements.gain_margin_db), float(requirements.phase_margin_deg)
    out = {
        "stable": (1.0, -1),
        "min_damping_ratio": (float(requirements.min_damping_ratio), 1),
        "gain_margin_db": (gain, 1),
        "phase_margin_deg": (phase, 1),
        "sensor_gain_margin_db": (gain, 1),
        "sensor_phase_margin_deg": (phase, 1),
    }
    if getattr(requirements, "delay_margin_steps", None) is not None:
        out["delay_margin_steps"] = (float(requirements.delay_margin_steps), 1)
    if getattr(requirements, "sensitivity_peak_db", None) is not None:
        out["sensitivity_peak_db"] = (float(requirements.sensitivity_peak_db), -1)
    if getattr(requirements, "disk_margin_db", None) is not None:
        out["multiloop_disk_margin_db"] = (float(requirements.disk_margin_db), 1)
    return out


def requirement_excess(values: dict, requirements) -> dict:
    """``{requirement: (measured - required) / |required|}`` (``stable``: ``1 - radius``;
    an upper bound, ``sensitivity_peak_db``: ``(required - measured) / |required|``; a
    requirement of 0 divides by 1; a value not computed counts as -inf). The names of
    :data:`REQUIREMENTS` always, the envelope check's (:data:`ENVELOPE_VALUES`) where
    ``values`` holds them.

    Examples
    --------
    >>> from aeroservo.design.spec import Requirements
    >>> from aeroservo.verify.monte_carlo import requirement_excess
    >>> requirement_excess({"stable": 0.9, "min_damping_ratio": 0.03, "gain_margin_db": 9.0,
    ...                     "phase_margin_deg": 45.0}, Requirements())["gain_margin_db"]
    0.5
    """
    required = _required(requirements)
    names = [*REQUIREMENTS, *(n for n in ENVELOPE_VALUES if n in values and n in required)]
    excess = {}
    for name in names:
        (r, sense), m = required[name], float(values.get(name, math.nan))
        excess[name] = -math.inf if math.isnan(m) else sense * (m - r) / (abs(r) or 1.0)
    return excess


def requirement_score(values: dict, requirements) -> tuple[tuple, float]:
    """The failed requirements and the smallest normalised excess over them.

    Parameters
    ----------
    values : dict
        ``stable`` (spectral radius), ``min_damping_ratio``, ``gain_margin_db``,
        ``phase_margin_deg``.
    requirements : Requirements

    Returns
    -------
    failures : tuple of str
    score : float
        ``min_r (measured - required) / |required|``; the spectral radius counts as
        ``(1 - radius) / 1``.

    Examples
    --------
    >>> from aeroservo.design.spec import Requirements
    >>> from aeroservo.verify.monte_carlo import requirement_score
    >>> values = {"stable": 0.99, "min_damping_ratio": 0.03, "gain_margin_db": 3.0,
    ...           "phase_margin_deg": 60.0}
    >>> requirement_score(values, Requirements())
    (('gain_margin_db',), -0.5)
    """
    excess = requirement_excess(values, requirements)
    failures = tuple(n for n in REQUIREMENTS if not excess[n] >= (1e-300 if n == "stable" else 0))
    return failures, float(min(excess.values()))


def delayed_realisation(realisation, steps: int):
    """``(A, B, C, D)`` of ``K(z) z^-steps``: ``steps`` delay registers on each input.

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.verify.monte_carlo import delayed_realisation
    >>> K = (np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), np.array([[1.0, 2.0]]))
    >>> [M.shape for M in delayed_realisation(K, 1)]
    [(2, 2), (2, 2), (1, 2), (1, 2)]
    """
    A, B, C, D = (np.atleast_2d(np.asarray(M, dtype=float)) for M in realisation)
    n, m = A.shape[0], B.shape[1]
    if steps <= 0:
        return A.reshape(n, n), B.reshape(n, m), C.reshape(1, n), D.reshape(1, m)
    nd = steps * m
    Ad = np.zeros((nd, nd))
    Ad[m:, :-m] = np.eye(nd - m)  # register j+1 <- register j
    Bd = np.zeros((nd, m))
    Bd[:m] = np.eye(m)
    out = np.zeros((m, nd))
    out[:, -m:] = np.eye(m)  # the oldest register feeds the controller
    A_new = np.block([[Ad, np.zeros((nd, n))], [B.reshape(n, m) @ out, A.reshape(n, n)]])
    B_new = np.vstack([Bd, np.zeros((n, m))])
    C_new = np.hstack([D.reshape(1, m) @ out, C.reshape(1, n)])
    return A_new, B_new, C_new, np.zeros((1, m))


def certify_at_speeds(
    case,
    controller,
    model_at,
    *,
    speeds_m_s,
    actuator=None,
    extra_delay_steps: int = 0,
    requirements=None,
) -> SampleCheck:
    """The full-order certificate of ``controller`` on ``model_at(v)`` at each speed, worst
    over the speeds (the default ``check`` of :func:`monte_carlo_clearance`).

    Parameters
    ----------
    case : WingCase
        The (perturbed) wing: its aileron limits and root chord.
    controller : aeroservo.controllers.Controller
        Flown as the march flies it at each speed (``for_march``).
    model_at : callable
        ``model_at(speed_m_s) -> LinearModel``.
    speeds_m_s : sequence of float
        Design points, band edges, the top speed [m/s].
    actuator : Actuator, optional
        Default: ideal, with the case's limits.
    extra_delay_steps : int
        Whole steps added to the loop (:func:`delayed_realisation`).
    requirements : Requirements, optional
        Default: :class:`aeroservo.design.spec.Requirements`'s defaults.

    Returns
    -------
    SampleCheck

    Examples
    --------
    >>> check = certify_at_speeds(case, law, model_at, speeds_m_s=[90.0])  # doctest: +SKIP

    (Full-order wing models: run by tests/verify/test_uncertainty.py.)
    """
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.controllers import Actuator
    from aeroservo.design.certificate import certify
    from aeroservo.design.plant import design_plant
    from aeroservo.design.spec import Requirements
    from aeroservo.workflows.stages import MIN_STRUCTURAL_SHARE

    req = requirements if requirements is not None else Requirements()
    surface = primary_surface(case)  # the surface a one-input law commands (verify/surfaces)
    act = actuator or Actuator(
        max_deflection_rad=surface.max_deflection_rad, max_rate_rad_s=surface.max_rate_rad_s
    )
    worst = {"stable": -math.inf, "min_damping_ratio": math.inf}
    worst |= {"gain_margin_db": math.inf, "phase_margin_deg": math.inf}
    where = {}
    for v in speeds_m_s:
        model = model_at(float(v))
        law = controller.for_march(speed_m_s=float(v), dt_s=model.dt_s)
        plant = design_plant(
            model.system,
            list(law.sensors),
            {signals.TIP_TWIST: math.radians(1.0)},
            max_deflection_rad=act.max_deflection_rad,
            max_rate_rad_s=act.max_rate_rad_s,
            actuator=act,
            speed_m_s=float(v),
        )
        labels = list(model.system.state_labels)
        circ = math.pi * float(v) * case.geometry.root_chord_m

        def select(zv, V, labels=labels, n_q=model.n_q, circ=circ):
            return structural_mode_mask(zv, V, labels, n_q, circ, min_share=MIN_STRUCTURAL_SHARE)

        cert = certify(
            plant, delayed_realisation(law.realisation(), extra_delay_steps), select_modes=select
        )
        radius = cert.spectral_radius if cert.stable else max(cert.spectral_radius, 1.0)
        found = {
            "stable": radius,
            "min_damping_ratio": cert.min_damping_ratio,
            "gain_margin_db": cert.gain_margin_db,
            "phase_margin_deg": abs(cert.phase_margin_deg),
        }
        for name, value in found.items():
            worse = value > worst[name] if name == "stable" else not value >= worst[name]
            if worse:
                worst[name], where[name] = float(value), float(v)
    failures, score = requirement_score(worst, req)
    points = tuple(sorted(float(v) for v in speeds_m_s))
    return SampleCheck(not failures, failures, worst, where, score, points)


class _DelayedLaw:
    """A law flown with ``steps`` whole delay steps in front of its inputs
    (:func:`delayed_realisation`), as the envelope certificate flies it: the same schedule
    points, band edges and band switch as the law itself."""

    def __init__(self, law, steps: int):
        self.law, self.steps = law, int(steps)
        self.sensors = tuple(law.sensors)
        self.edges_m_s = tuple(getattr(law, "edges_m_s", ()))
        self.laws = tuple(getattr(law, "laws", (law,)))

    def band_index(self, speed_m_s: float) -> int:
        return self.law.band_index(speed_m_s) if hasattr(self.law, "band_index") else 0

    def for_march(self, *, speed_m_s: float, dt_s: float):
        from aeroservo.controllers import StateSpaceController

        flown = self.law.for_march(speed_m_s=speed_m_s, dt_s=dt_s)
        A, B, C, D = delayed_realisation(flown.realisation(), self.steps)
        return StateSpaceController(A, B, C, D, flown.sensors, dt_s=dt_s)


def _envelope_requirements(requirements):
    """:class:`EnvelopeRequirements` of a spec's ``Requirements`` (damping and margins; the
    delay and ``|S|`` fields where it has them, else the envelope's defaults)."""
    from aeroservo.verify.envelope import EnvelopeRequirements

    if requirements is None or isinstance(requirements, EnvelopeRequirements):
        return requirements or EnvelopeRequirements()
    fields = ("min_damping_ratio", "gain_margin_db", "phase_margin_deg")
    fields += ("delay_margin_steps", "sensitivity_peak_db", "disk_margin_db")
    given = {f: float(getattr(requirements, f)) for f in fields
             if getattr(requirements, f, None) is not None}  # fmt: skip
    return EnvelopeRequirements(**given)


def _envelope_values(cert) -> tuple[dict, dict]:
    """The scored worst values of an envelope certificate and where they occur [m/s]."""
    worst = cert.worst()
    radius = max((p.certificate.spectral_radius for p in cert.points), default=math.nan)
    unstable = [p.speed_m_s for p in cert.points if not p.certificate.stable]
    values = {"stable": radius if not unstable else max(radius, 1.0)}
    where = {"stable": unstable[0] if unstable else None}
    for name in ("min_damping_ratio", "gain_margin_db", "phase_margin_deg",
                 "delay_margin_steps", "sensitivity_peak_db"):  # fmt: skip
        values[name], where[name] = worst[name]
    values["phase_margin_deg"] = abs(values["phase_margin_deg"])
    if "multiloop_disk_margin_db" in worst:  # the multiloop disk at the sensors
        values["multiloop_disk_margin_db"], where["multiloop_disk_margin_db"] = worst[
            "multiloop_disk_margin_db"
        ]
    for key, name in (("gain", "sensor_gain_margin_db"), ("phase", "sensor_phase_margin_deg")):
        rows = [
            (min(m["gain_margin_high_db"], -m["gain_margin_low_db"])
             if key == "gain" else m["phase_margin_deg"], p.speed_m_s)
            for p in cert.points if p.certificate.stable
            for m in p.certificate.sensor_margins
        ]  # fmt: skip
        if rows:
            values[name], where[name] = min(rows, key=lambda r: r[0])
    for name in ("absolute_flutter_speed_m_s", "robust_flutter_speed_m_s"):
        speed = getattr(cert, name)
        values[name] = math.inf if speed is None else float(speed)
    return values, {k: (None if v is None or not math.isfinite(v) else float(v))
                    for k, v in where.items()}  # fmt: skip


def certify_envelope_sample(
    case,
    controller,
    model_at,
    *,
    v_min_m_s: float,
    v_max_m_s: float,
    design_speeds_m_s=(),
    actuator=None,
    extra_delay_steps: int = 0,
    requirements=None,
    speed_tol_m_s: float = 0.2,
    track_spectrum: bool = True,
) -> SampleCheck:
    """The envelope certificate (:func:`aeroservo.verify.envelope.certify_envelope`) of one
    sample: ``controller`` flown with ``extra_delay_steps`` on ``model_at``'s wing over
    ``[v_min, v_max]``, the grid no coarser than 5 % of V with every design point, schedule
    point and band edge, refined where the tracked modes, the damping or the gain margin move
    fast or a mode does not continue, the flutter speeds bisected.

    Parameters
    ----------
    case : WingCase
        The (perturbed) wing.
    controller : aeroservo.controllers.Controller
    model_at : callable
        ``model_at(speed_m_s) -> LinearModel`` (the sample's :class:`PerturbedModels`).
    v_min_m_s, v_max_m_s : float
        The envelope [m/s].
    design_speeds_m_s : sequence of float
        Put on the grid.
    actuator : Actuator, optional
        The sample's actuator (default: ideal, the case's limits).
    extra_delay_steps : int
        Whole steps added to the loop (:func:`delayed_realisation`).
    requirements : EnvelopeRequirements or Requirements, optional
        The design record's (``envelope_defaults``); default: ``EnvelopeRequirements()``.
    speed_tol_m_s : float
        Bisection tolerance of the flutter speeds [m/s].
    track_spectrum : bool
        Each point's outer eigenvalues continued from its nearest certified neighbour's (the
        sample's own loop; proven by the argument principle, else Arnoldi): see
        :func:`~aeroservo.verify.envelope.certify_envelope`.

    Returns
    -------
    SampleCheck
        ``passed`` and ``failures`` the envelope certificate's (named requirements);
        ``values`` the worst over the envelope of ``stable`` (spectral radius),
        ``min_damping_ratio``, the margins at the actuator, the sensors' loop-at-a-time
        margins, ``delay_margin_steps``, ``sensitivity_peak_db``, the multiloop disk
        margin at the sensors (``multiloop_disk_margin_db``), and the
        ``absolute_flutter_speed_m_s`` / ``robust_flutter_speed_m_s`` (inf: none up to
        ``v_max``); ``worst_speeds_m_s`` where each occurs.

    Examples
    --------
    The toy torsion mode with a small twist-rate gain, one step of extra delay:

    >>> from aeroservo.controllers import StaticOutputFeedback
    >>> from aeroservo.design.plant import torsion_mode_model
    >>> from aeroservo.verify.envelope import EnvelopeRequirements
    >>> from aeroservo.verify.monte_carlo import certify_envelope_sample
    >>> law = StaticOutputFeedback(["twist_rate_rad_s"], [[0.05]])
    >>> check = certify_envelope_sample(
    ...     None, law, lambda v: torsion_mode_model(), v_min_m_s=50.0, v_max_m_s=60.0,
    ...     extra_delay_steps=1, requirements=EnvelopeRequirements(min_damping_ratio=0.02))
    >>> check.passed, check.values["absolute_flutter_speed_m_s"]
    (True, inf)
    """
    from aeroservo.verify.envelope import certify_envelope

    law = controller if extra_delay_steps <= 0 else _DelayedLaw(controller, extra_delay_steps)
    req = _envelope_requirements(requirements)
    cert = certify_envelope(
        case,
        law,
        v_min_m_s,
        v_max_m_s,
        model_at=model_at,
        design_speeds_m_s=design_speeds_m_s,
        requirements=req,
        actuator=actuator,
        speed_tol_m_s=speed_tol_m_s,
        loop_response=False,
        track_spectrum=track_spectrum,
    )
    values, where = _envelope_values(cert)
    _, score = requirement_score(values, req)
    points = tuple(float(v) for v in cert.speeds_m_s)
    return SampleCheck(cert.passed, tuple(cert.failures), values, where, score, points)


def _linearize_kwargs(case, linearize_kwargs) -> dict:
    if linearize_kwargs is not None:
        return dict(linearize_kwargs)
    if case.flight.trim_lift_N is None:
        raise CaseError(
            "linearize_kwargs = None and flight.trim_lift_N = None: give the operating point "
            "({'alpha_rad': ...} or {'trim_lift_N': ...})"
        )
    return {"trim_lift_N": float(case.flight.trim_lift_N)}


#: Nominal aerodynamic parts a process keeps (least recently used dropped): the envelope's
#: grid and the refinements the samples share; a sample's own bisection speeds age out.
MAX_KEPT_SPEEDS = 64
#: Seconds a process waits for another's linearisation of a speed it claimed in the store
#: (a linearisation at the default lattice takes 1-4 s; a claim older than this is stale).
CLAIM_WAIT_S = 300.0
#: Seconds between two looks at a claimed speed's file.
CLAIM_POLL_S = 0.1


class NominalAero:
    """The nominal wing's aerodynamic parts, linearised once per speed and kept.

    Parameters
    ----------
    case : WingCase
        The nominal wing.
    linearize_kwargs : dict
        The operating point (``alpha_rad`` or ``trim_lift_N``, as :func:`linearize`).
    store : str or Path, optional
        A folder that keeps every speed's part as a file (pickle, written atomically), shared
        by the workers and the reruns of one Monte Carlo work folder: a speed any process
        linearised is read back, not linearised again. The folder belongs to one nominal wing
        and operating point (the work folder's stamp holds them).
    """

    def __init__(self, case, linearize_kwargs: dict, store=None):
        self.case = case
        self.linearize_kwargs = dict(linearize_kwargs)
        self.store = None if store is None else Path(store)
        self._parts = collections.OrderedDict()
        #: Linearisations done (a speed asked again is not linearised again).
        self.linearisations = 0

    def _stored(self, key: float) -> Path | None:
        return None if self.store is None else self.store / f"aero_{key!r}.pkl"

    def _linearised(self, key: float):
        from aeroservo.linear.linearize import linearize
        from aeroservo.linear.perturbed import aero_part

        part = aero_part(linearize(self.case, speed_m_s=key, **self.linearize_kwargs))
        self.linearisations += 1
        return part

    def _shared(self, key: float, path: Path):
        """The part from the store, or linearised and stored. A process that linearises a
        speed first claims it (a ``.claim`` folder: ``mkdir`` is atomic and exclusive), so
        two workers walking the same grid do not both linearise it: the other waits for the
        file, at most :data:`CLAIM_WAIT_S` (a claim older than that, left by a killed
        worker, is taken over)."""
        import pickle

        claim = path.with_suffix(".claim")
        path.parent.mkdir(parents=True, exist_ok=True)
        deadline = time.monotonic() + CLAIM_WAIT_S
        while not path.exists():
            try:
                claim.mkdir()
            except FileExistsError:
                try:
                    stale = time.time() - claim.stat().st_mtime > CLAIM_WAIT_S
                except FileNotFoundError:  # released just now
                    continue
                if stale:  # left by a killed worker: taken over
                    with contextlib.suppress(OSError):
                        claim.rmdir()
                    continue
                if time.monotonic() > deadline:
                    break
                time.sleep(CLAIM_POLL_S)
                continue
            try:
                part = self._linearised(key)
                data = pickle.dumps(part, protocol=pickle.HIGHEST_PROTOCOL)
                atomic_write(path, lambda tmp, data=data: Path(tmp).write_bytes(data))
                return part
            finally:
                claim.rmdir()
        if path.exists():
            return pickle.loads(path.read_bytes())
        return self._linearised(key)  # the claim's holder is gone: do it here

    def at(self, speed_m_s: float):
        """:func:`aeroservo.linear.perturbed.aero_part` of the nominal model at the speed
        (kept for the next sample: the :data:`MAX_KEPT_SPEEDS` most recently used, and every
        one in ``store``)."""
        key = float(speed_m_s)
        if key not in self._parts:
            path = self._stored(key)
            self._parts[key] = self._linearised(key) if path is None else self._shared(key, path)
            while len(self._parts) > MAX_KEPT_SPEEDS:
                self._parts.popitem(last=False)
        self._parts.move_to_end(key)
        return self._parts[key]


class PerturbedModels:
    """``model_at(speed_m_s)`` of one sample's wing (see the module notes).

    Parameters
    ----------
    case : WingCase
        The nominal wing.
    parameters : dict
        The sample.
    nominal : NominalAero
        The nominal aerodynamics (shared by every sample of a process).
    reuse : bool
        Re-assemble the structure on the nominal aerodynamics (default), or re-linearise the
        perturbed case at each speed (its own trim and time step).
    """

    def __init__(self, case, parameters: dict, nominal: NominalAero, *, reuse: bool = True):
        self.case = perturbed_case(case, parameters)
        self.nominal = nominal
        self.reuse = reuse

    def __call__(self, speed_m_s: float):
        from aeroservo.linear.linearize import linearize
        from aeroservo.linear.perturbed import reassemble

        if self.reuse:
            return reassemble(self.nominal.at(speed_m_s), self.case)
        return linearize(self.case, speed_m_s=float(speed_m_s), **self.nominal.linearize_kwargs)


#: The nominal aerodynamics of this process (a worker keeps them between its samples).
_NOMINAL: dict = {}


def _nominal_for(case_toml: str, linearize_kwargs: dict, store=None) -> NominalAero:
    key = (hashlib.sha256(case_toml.encode()).hexdigest(), json.dumps(linearize_kwargs), store)
    if key not in _NOMINAL:
        from aeroservo.config import case_from_dict

        case = case_from_dict(tomllib.loads(case_toml), "Monte Carlo task")
        _NOMINAL.clear()  # one nominal wing per process at a time
        _NOMINAL[key] = NominalAero(case, linearize_kwargs, store=store)
    return _NOMINAL[key]


def _loop_actuator(case, parameters: dict):
    from aeroservo.controllers import Actuator

    surface = primary_surface(case)  # the surface a one-input law commands (verify/surfaces)
    return Actuator(
        time_constant_s=float(parameters.get("actuator_lag_s", 0.0)),
        max_deflection_rad=surface.max_deflection_rad,
        max_rate_rad_s=surface.max_rate_rad_s,
    )


def _check_sample(task: dict, parameters: dict) -> SampleCheck:
    nominal = _nominal_for(task["case_toml"], task["linearize_kwargs"], task.get("nominal_store"))
    structural = {k: v for k, v in parameters.items() if k in STRUCTURAL_PARAMETERS}
    model_at = PerturbedModels(nominal.case, structural, nominal, reuse=task["reuse"])
    delay = int(parameters.get("actuator_delay_steps", 0) + parameters.get("sensor_delay_steps", 0))
    return task["check"](
        model_at.case,
        task["controller"],
        model_at,
        actuator=_loop_actuator(model_at.case, parameters),
        extra_delay_steps=delay,
        requirements=task["requirements"],
    )


def _failed(exc: Exception) -> SampleCheck:
    """A sample whose model or check raised (no equilibrium, a diverging trim): not cleared."""
    name = f"model: {type(exc).__name__}: {exc}"
    return SampleCheck(False, (name,), {}, {}, -math.inf)


def run_sample(task: dict) -> dict:
    """One Monte Carlo sample (the pure task :func:`monte_carlo_clearance` maps).

    Parameters
    ----------
    task : dict
        ``index``, ``parameters``, ``case_toml``, ``linearize_kwargs``, ``controller``,
        ``check``, ``requirements``, ``reuse``; optionally ``nominal_store`` (the folder of
        :class:`NominalAero`'s parts shared by the workers).

    Returns
    -------
    dict
        ``index``, ``parameters``, the check's :meth:`SampleCheck.to_json`, ``seconds``
        (wall), ``cpu_seconds`` (this process's CPU time: the cost on a loaded machine) and
        ``nominal_linearisations`` (the nominal speeds this sample had to linearise: neither
        kept in the process nor in the store).

    Examples
    --------
    >>> result = run_sample(task)  # doctest: +SKIP

    (Run by tests/verify/test_uncertainty.py, serially and on dask workers.)
    """
    from aeroservo.errors import AeroservoError

    t0, c0 = time.perf_counter(), time.process_time()
    nominal, before = None, 0
    try:
        nominal = _nominal_for(
            task["case_toml"], task["linearize_kwargs"], task.get("nominal_store")
        )
        before = nominal.linearisations
        check = _check_sample(task, task["parameters"])
    except AeroservoError as exc:
        check = _failed(exc)
    return {
        "index": task["index"],
        "parameters": dict(task["parameters"]),
        **check.to_json(),
        "seconds": time.perf_counter() - t0,
        "cpu_seconds": time.process_time() - c0,
        "nominal_linearisations": 0 if nominal is None else nominal.linearisations - before,
    }


#: Score given to the optimiser for a point whose model or check failed (a finite stand-in
#: for -inf, which Nelder-Mead cannot order).
FAILED_SCORE = -1.0e6


def _search_space(declaration: UncertaintyDeclaration, start: dict):
    names = [
        n
        for n in declaration.names
        if n not in INTEGER_PARAMETERS and np.ptp(declaration.parameters[n].box()) > 0
    ]
    boxes = np.array([declaration.parameters[n].box() for n in names], dtype=float).reshape(-1, 2)
    fixed = {n: start[n] for n in declaration.names if n not in names}
    x0 = np.array([(start[n] - lo) / (hi - lo) for n, (lo, hi) in zip(names, boxes, strict=True)])
    return names, boxes, fixed, np.clip(x0, 0.0, 1.0)


def _simplex(x0: np.ndarray, step: float = 0.25) -> np.ndarray:
    """Nelder-Mead's first simplex: ``x0`` and one step along each axis, into the box."""
    pts = [x0]
    for i in range(x0.size):
        p = x0.copy()
        p[i] = x0[i] + step if x0[i] + step <= 1.0 else x0[i] - step
        pts.append(p)
    return np.array(pts)


def run_worst_case_start(task: dict) -> dict:
    """One start of the worst-case search (a pure task; see the module notes).

    Parameters
    ----------
    task : dict
        :func:`run_sample`'s keys with ``parameters`` the start, plus ``declaration`` (its
        dict), ``max_evaluations`` and ``start_index``.

    Returns
    -------
    dict
        ``start_index``, the lowest-score point's ``parameters`` and its check, ``evaluations``.

    Examples
    --------
    >>> best = run_worst_case_start(task)  # doctest: +SKIP

    (Run by tests/verify/test_uncertainty.py.)
    """
    import scipy.optimize

    from aeroservo.errors import AeroservoError

    declaration = UncertaintyDeclaration.from_dict(task["declaration"])
    names, boxes, fixed, x0 = _search_space(declaration, task["parameters"])
    best = {}
    count = [0]

    def point(x):
        values = boxes[:, 0] + np.clip(x, 0.0, 1.0) * (boxes[:, 1] - boxes[:, 0])
        return {**fixed, **{n: float(v) for n, v in zip(names, values, strict=True)}}

    def score(x):
        params = point(x)
        count[0] += 1
        try:
            check = _check_sample(task, params)
        except AeroservoError as exc:
            check = _failed(exc)
        if not best or check.score < best["check"].score:
            best.update(parameters=params, check=check)
        return max(check.score, FAILED_SCORE)

    t0 = time.perf_counter()
    if names:
        scipy.optimize.minimize(
            score,
            x0,
            method="Nelder-Mead",
            bounds=[(0.0, 1.0)] * len(names),
            options={
                "maxfev": int(task["max_evaluations"]),
                "initial_simplex": _simplex(x0),
                "xatol": 1e-3,
                "fatol": 1e-4,
            },
        )
    else:
        score(x0)
    return {
        "start_index": task["start_index"],
        "parameters": best["parameters"],
        **best["check"].to_json(),
        "evaluations": count[0],
        "seconds": time.perf_counter() - t0,
    }


@dataclasses.dataclass(frozen=True, eq=False)
class MonteCarloClearance:
    """The Monte Carlo clearance of a controller (see the module notes; each field is
    documented where it is declared)."""

    #: What was uncertain (:class:`UncertaintyDeclaration`).
    declaration: UncertaintyDeclaration
    #: The requirements scored (:class:`aeroservo.design.spec.Requirements`).
    requirements: object
    #: :func:`run_sample`'s results, by index.
    samples: list
    #: :func:`run_worst_case_start`'s results, one per start.
    worst_case: list
    #: The samples re-assembled the structure on the nominal aerodynamics.
    reuse: bool = True
    #: Wall time of the run (samples and search) [s].
    seconds: float = 0.0
    #: Workers the tasks ran on (1 serial).
    n_workers: int = 1

    @property
    def n_samples(self) -> int:
        return len(self.samples)

    @property
    def n_cleared(self) -> int:
        return sum(bool(s["passed"]) for s in self.samples)

    @property
    def cleared_fraction(self) -> float:
        """Fraction of the samples that met every requirement."""
        return self.n_cleared / self.n_samples if self.samples else math.nan

    @property
    def confidence_interval(self) -> tuple[float, float]:
        """Wilson's 95 % interval of the cleared fraction."""
        return wilson_interval(self.n_cleared, self.n_samples)

    def worst(self) -> dict:
        """The lowest-score point of the samples and the search: ``parameters``,
        ``failing_requirement`` (the requirement furthest from met; met or not: see
        ``passed``), ``value`` (its measured value), ``score``, ``passed``, ``source``."""
        pool = [(s["score"], f"sample {s['index']}", s) for s in self.samples]
        pool += [(w["score"], f"worst-case search from sample {w['start_index']}", w)
                 for w in self.worst_case]  # fmt: skip
        score, source, item = min(pool, key=lambda p: _as_float(p[0]))
        if item["failures"] and str(item["failures"][0]).startswith("model:"):
            name, value = item["failures"][0], None
        else:
            excess = requirement_excess(
                {k: _as_float(v) for k, v in item["values"].items()}, self.requirements
            )
            name = min(excess, key=excess.get)
            value = item["values"].get(name)
        return {
            "parameters": dict(item["parameters"]),
            "failing_requirement": name,
            "value": value,
            "score": score,
            "passed": bool(item["passed"]),
            "source": source,
        }

    def to_json(self) -> dict:
        """``samples`` (the count), ``cleared_fraction``, ``confidence_interval`` (Wilson,
        95 %), ``worst`` and what the run was (declaration, search, per-sample results)."""
        return {
            "samples": self.n_samples,
            "cleared": self.n_cleared,
            "cleared_fraction": self.cleared_fraction,
            "confidence_interval": list(self.confidence_interval),
            "confidence_level": 0.95,
            "interval": "wilson",
            "worst": self.worst(),
            "declaration": self.declaration.to_dict(),
            "requirements": _requirements_dict(self.requirements),
            "structural_reuse": self.reuse,
            "seconds": self.seconds,
            "workers": self.n_workers,
            "worst_case_search": list(self.worst_case),
            "sample_results": list(self.samples),
        }

    def write_histogram(self, path) -> Path:
        """PNG histograms of the samples' score and minimum damping ratio, the requirement
        marked (written atomically)."""
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        score = np.array([_as_float(s["score"]) for s in self.samples])
        zeta = np.array([_as_float(s["values"].get("min_damping_ratio")) for s in self.samples])
        fig = Figure(figsize=(8.0, 3.2), dpi=100, layout="constrained")
        FigureCanvasAgg(fig)
        axes = fig.subplots(1, 2)
        for ax, data, line, label in (
            (axes[0], score, 0.0, "worst normalised margin (score) [-]"),
            (axes[1], zeta, self.requirements.min_damping_ratio, "minimum damping ratio [-]"),
        ):
            finite = data[np.isfinite(data)]
            if finite.size:
                ax.hist(finite, bins=max(5, min(30, finite.size // 4)), color="0.55")
            ax.axvline(line, color="C3", label="requirement")
            ax.set_xlabel(label)
            ax.set_ylabel("samples")
            ax.legend(loc="best", fontsize=8)
        fig.suptitle(
            f"Monte Carlo: {self.n_cleared} of {self.n_samples} cleared "
            f"(95 % CI {self.confidence_interval[0]:.3f}-{self.confidence_interval[1]:.3f})"
        )
        return atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"))


def _requirements_dict(requirements) -> dict:
    if dataclasses.is_dataclass(requirements):
        return dataclasses.asdict(requirements)
    return requirements.model_dump()


def _as_float(x) -> float:
    if x is None:
        return math.nan
    return float(x)  # "inf", "-inf", "nan" strings parse too


def _describe_check(check) -> str:
    """The check's name and bound arguments (no memory addresses: stable across runs)."""
    import functools

    if isinstance(check, functools.partial):
        inner = _describe_check(check.func)
        return f"{inner}(*{check.args!r}, **{sorted(check.keywords.items())!r})"
    return f"{getattr(check, '__module__', '?')}.{getattr(check, '__qualname__', repr(check))}"


def _stamp(base: dict, declaration, n_samples: int) -> str:
    """A digest of everything a sample's result depends on (the work folder's key)."""
    text = json.dumps(
        {
            "case_toml": base["case_toml"],
            "controller": base["controller"].to_dict(),
            "linearize_kwargs": base["linearize_kwargs"],
            "check": _describe_check(base["check"]),
            "requirements": _requirements_dict(base["requirements"]),
            "reuse": base["reuse"],
            "declaration": declaration.to_dict(),
            "samples": n_samples,
        },
        sort_keys=True,
        default=repr,
    )
    return hashlib.sha256(text.encode()).hexdigest()


def _work_folder(work_dir, stamp: str) -> tuple[Path | None, dict]:
    """The folder and the samples already in it (a rerun computes only the rest)."""
    if work_dir is None:
        return None, {}
    folder = Path(work_dir)
    folder.mkdir(parents=True, exist_ok=True)
    stamp_file = folder / "monte_carlo_stamp.json"
    if stamp_file.exists():
        held = json.loads(stamp_file.read_text()).get("stamp")
        if held != stamp:
            raise CaseError(
                f"work_dir = {str(folder)!r}: holds a Monte Carlo run of other inputs "
                "(case, controller, declaration, samples or check); use another folder"
            )
    else:
        atomic_write(stamp_file, lambda tmp: Path(tmp).write_text(json.dumps({"stamp": stamp})))
    done = {}
    for path in sorted(folder.glob("sample_*.json")):
        result = json.loads(path.read_text())
        done[int(result["index"])] = result
    return folder, done


def _keep(folder: Path | None, result: dict) -> None:
    if folder is not None:
        text = json.dumps(result)
        atomic_write(
            folder / f"sample_{int(result['index']):05d}.json",
            lambda tmp: Path(tmp).write_text(text),
        )


def monte_carlo_clearance(
    case,
    controller,
    declaration: UncertaintyDeclaration | None = None,
    *,
    n_samples: int = 200,
    speeds_m_s=None,
    envelope_m_s=None,
    check=None,
    linearize_kwargs: dict | None = None,
    requirements=None,
    executor=None,
    work_dir=None,
    worst_case_starts: int = 2,
    worst_case_evaluations: int = 16,
    reuse: bool = True,
    progress=None,
) -> MonteCarloClearance:
    """Monte Carlo clearance and worst-case search (see the module notes).

    Parameters
    ----------
    case : WingCase
        The nominal wing.
    controller : aeroservo.controllers.Controller
    declaration : UncertaintyDeclaration, optional
        Default: :meth:`UncertaintyDeclaration.default`.
    n_samples : int
    speeds_m_s : sequence of float, optional
        The default check's speeds (design points, band edges, top speed) [m/s]; required
        unless ``check`` or ``envelope_m_s`` is given (with ``envelope_m_s``: the design
        points put on the envelope's grid).
    envelope_m_s : (float, float), optional
        ``(v_min, v_max)``: each sample's check is the envelope certificate over it
        (:func:`certify_envelope_sample`), scored against ``requirements`` as
        :class:`~aeroservo.verify.envelope.EnvelopeRequirements` (the design record's:
        ``envelope_defaults``).
    check : callable, optional
        ``check(case, controller, model_at, *, actuator, extra_delay_steps, requirements)``
        returning a :class:`SampleCheck`-like object; picklable for dask. Default:
        :func:`certify_at_speeds` at ``speeds_m_s``.
    linearize_kwargs : dict, optional
        The operating point of the nominal models; default: trimmed to the case's
        ``flight.trim_lift_N``.
    requirements : Requirements, optional
    executor : ExecutorOptions, optional
        Default: serial in this process.
    work_dir : str or Path, optional
        Folder keeping each sample's result as it arrives (a rerun resumes).
    worst_case_starts : int
        Worst samples the local search starts from (0: no search).
    worst_case_evaluations : int
        Checks per start.
    reuse : bool
        Structural re-assembly on the nominal aerodynamics (True) or a full
        re-linearisation of each perturbed case.
    progress : ProgressCallback, optional
        ``progress("monte carlo", done, n_samples)``.

    Returns
    -------
    MonteCarloClearance

    Examples
    --------
    >>> result = monte_carlo_clearance(case, law, speeds_m_s=[90.0, 110.0])  # doctest: +SKIP
    >>> result.to_json()["cleared_fraction"]  # doctest: +SKIP

    (Run by tests/verify/test_uncertainty.py on a coarse lattice; benchmarks/monte_carlo.py
    at the default lattice.)
    """
    import functools

    from aeroservo.config import case_to_toml
    from aeroservo.design.spec import Requirements
    from aeroservo.sweeps.executor import ExecutorOptions

    decl = declaration if declaration is not None else UncertaintyDeclaration.default()
    if check is None and envelope_m_s is not None:
        lo, hi = (float(v) for v in envelope_m_s)
        design = tuple(map(float, speeds_m_s or ()))
        check = functools.partial(
            certify_envelope_sample, v_min_m_s=lo, v_max_m_s=hi, design_speeds_m_s=design
        )
        requirements = _envelope_requirements(requirements)
    if check is None:
        if not speeds_m_s:
            raise CaseError("speeds_m_s = None: the default check needs the speeds to certify")
        check = functools.partial(certify_at_speeds, speeds_m_s=tuple(map(float, speeds_m_s)))
    base = {
        "case_toml": case_to_toml(case),
        "linearize_kwargs": _linearize_kwargs(case, linearize_kwargs),
        "controller": controller,
        "check": check,
        "requirements": requirements if requirements is not None else Requirements(),
        "reuse": bool(reuse),
    }
    draws = decl.sample(n_samples)
    folder, done = _work_folder(work_dir, _stamp(base, decl, n_samples))
    # the nominal aerodynamics every worker reads and writes (the stamp holds case and point)
    base["nominal_store"] = None if folder is None else str(folder / "nominal")
    say = progress or (lambda *_: None)
    todo = [dict(base, index=i, parameters=p) for i, p in enumerate(draws) if i not in done]
    t0 = time.perf_counter()
    options = executor if executor is not None else ExecutorOptions(workers=0)

    def take(result):
        done[int(result["index"])] = result
        _keep(folder, result)
        say("monte carlo", len(done), n_samples)

    with options.session() as session:
        say("monte carlo", len(done), n_samples)
        session.map(run_sample, todo, on_result=take)
        samples = [done[i] for i in range(n_samples)]
        ranked = sorted(samples, key=lambda s: _as_float(s["score"]))[: max(worst_case_starts, 0)]
        starts = [
            dict(
                base,
                index=-1,
                start_index=s["index"],
                parameters=s["parameters"],
                declaration=decl.to_dict(),
                max_evaluations=int(worst_case_evaluations),
            )
            for s in ranked
        ]
        search = session.map(run_worst_case_start, starts)
        n_workers = session.n_workers
    return MonteCarloClearance(
        declaration=decl,
        requirements=base["requirements"],
        samples=samples,
        worst_case=search,
        reuse=bool(reuse),
        seconds=time.perf_counter() - t0,
        n_workers=n_workers,
    )
