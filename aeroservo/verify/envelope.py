r"""The envelope certificate: a controller's full-order linear closed loops checked on a speed
grid refined until the eigenvalues are tracked continuously from point to point.

:func:`certify_envelope` flies the law exactly as the march flies it
(``law.for_march(speed_m_s=V, dt_s=dt)``: the same linear interpolation of a gain schedule
in speed, the same band switch of :class:`aeroservo.controllers.SpeedBands`, an edge flying
the upper band) and certifies each point with :func:`aeroservo.design.certificate.certify`
(eigenvalues, every-mode damping, two-sided gain, phase, disk and delay margins at the
actuator, loop-at-a-time margins at each sensor, sensitivity peaks, stability counted twice).

The grid:

1. the envelope's ends, every design point, every gain-schedule point and every band edge
   inside it (an edge twice: just below it, flying the lower band, and on it), filled
   geometrically so that no interval is wider than :data:`MAX_SPACING_FRACTION` x V;
2. each interval (not across a band switch, where the law changes) is halved while the
   tracked closed-loop modes are not continuous across it (the structural part of each
   mode's eigenvector matched one to one, by the largest total overlap, every overlap at
   least :data:`MIN_OVERLAP`, for the n_q modes of largest structural share at either end
   with ``|s|`` below the Nyquist frequency; weaker ones may enter or leave the selection),
   the every-mode minimum damping ratio moves more than :data:`MAX_DAMPING_STEP` or (both
   ends stable) the gain margin more than :data:`MAX_MARGIN_STEP_DB`, down to
   :data:`MIN_SPACING_FRACTION` x V (an interval still not continuous there is reported,
   ``unresolved_m_s``, and is a failure: nothing is claimed across it);
3. the absolute closed-loop flutter speed (first closed-loop eigenvalue on or outside the
   unit circle) and the robust flutter speed (first speed at which any loop-at-a-time margin
   -- gain, phase or delay, at the actuator or at a sensor -- falls below its requirement,
   or the loop is not stable) are bisected between the grid points that bracket them, to
   ``speed_tol_m_s``.

``model_at(speed_m_s)`` is the seam for other models (the Monte Carlo clearance passes its
perturbed wing): a callable returning the full-order discrete wing model at a speed, a
:class:`aeroservo.linear.LinearModel` or a ``control.StateSpace`` with the named inputs
(``aileron_deflection_rad``, ``gust_velocity_m_s``) and outputs of a wing model. Default:
:func:`aeroservo.linear.linearize` of the case at the trim (each speed's trim started from
the nearest solved speed's angle). With a ``LinearModel`` the modes are chosen as the design
chain's certificate chooses them (the structural share,
:func:`aeroservo.aeroelastic.velocity_locus.structural_mode_mask`) and tracked by their
``q, qdot`` part; otherwise every eigenvalue of ``|s| <= 0.2 pi / dt`` in the upper
half-plane (the certificate's generic choice), tracked by the wing states.

Each point's outer closed-loop eigenvalues are continued from the nearest point already
certified (``track_spectrum``, default on: :func:`aeroservo.design.certificate.certify`'s
``spectrum_start``, Rayleigh-Ritz on the neighbour's eigenvectors and Newton on the
copies-eliminated characteristic matrix: 0.08-0.09 CPU s against Arnoldi's 0.37-0.46 s
at 1167 states, the argument-principle count, 0.09-0.13 s, either way); the result is kept
only when the argument principle counts exactly the continued eigenvalues outside the circle,
else the point's eigenvalues come from Arnoldi as without it.
So every point has the full certificate, its eigenvalues proven either way; the per-point
rows say which (``eigenvalue_method``). The start is the same loop at another speed of the
same order, never another model's (a lattice whose step is fixed changes its wake rows with
the speed: there only points of equal order continue). Fixed speeds closer than
:data:`KNOT_RTOL` are one grid knot.

Limits: the certificate is linear and at constant speed (a band switch's transient in a
speed-varying flight is the march's; the schedule's time variation is not modelled), and a
branch event narrower than :data:`MIN_SPACING_FRACTION` x V between two continuous points is
not seen.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import scipy.optimize

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "CS25_WIDENING",
    "MAX_DAMPING_STEP",
    "MAX_MARGIN_STEP_DB",
    "MAX_SPACING_FRACTION",
    "MIN_OVERLAP",
    "MIN_SPACING_FRACTION",
    "EnvelopeCertificate",
    "EnvelopePoint",
    "EnvelopeRequirements",
    "certify_envelope",
    "default_envelope",
    "envelope_defaults",
    "law_speeds",
]

#: The design range widened by this above (CS 25.629: aeroelastic stability to 1.15 V_D).
CS25_WIDENING = 1.15
#: No grid interval wider than this x V.
MAX_SPACING_FRACTION = 0.05
#: No interval is halved below this x V.
MIN_SPACING_FRACTION = 0.001
#: Smallest eigenvector overlap ``|v_a^H v_b|`` (unit vectors, structural part) of a mode
#: continued from one grid point to the next.
MIN_OVERLAP = 0.9
#: Largest change of the every-mode minimum damping ratio across an interval.
MAX_DAMPING_STEP = 0.005
#: Largest change of the gain margin across an interval [dB].
MAX_MARGIN_STEP_DB = 1.0
#: At most this many points (grid and bisections).
MAX_POINTS = 400
#: Fixed speeds closer than this (relative) are one knot of the grid (a design point and a
#: schedule point that differ in rounding, 129.944 and 129.94400000000002; a band edge's
#: twin below it is 1e-9 away and stays).
KNOT_RTOL = 1e-12


@dataclasses.dataclass(frozen=True)
class EnvelopeRequirements:
    """What every point of the envelope must meet.

    Attributes
    ----------
    min_damping_ratio : float
        Every aeroelastic mode's damping ratio [-].
    gain_margin_db, phase_margin_deg : float
        Loop-at-a-time margins, at the actuator and at each sensor [dB], [deg].
    delay_margin_steps : float
        Extra loop delay the actuator loop tolerates, in controller steps [-].
    sensitivity_peak_db : float
        Largest allowed ``|S|`` peak [dB].
    disk_margin_db : float or None
        The multiloop disk margin at the sensors (every sensor channel perturbed at once,
        independently), as the gain margin of its balanced disk [dB]; None: reported, not
        required.
    """

    min_damping_ratio: float = 0.015
    gain_margin_db: float = 6.0
    phase_margin_deg: float = 45.0
    delay_margin_steps: float = 1.0
    sensitivity_peak_db: float = 6.0
    disk_margin_db: float | None = None

    @classmethod
    def from_spec(cls, spec) -> EnvelopeRequirements:
        """The spec's ``[requirements]``: damping, margins, delay margin, ``|S|`` peak and the
        multiloop disk margin (:class:`aeroservo.design.spec.Requirements`).

        Examples
        --------
        >>> from aeroservo.design.spec import load_spec, parse_spec
        >>> from aeroservo.verify.envelope import EnvelopeRequirements
        >>> EnvelopeRequirements.from_spec(load_spec("velocity-multipoint")).gain_margin_db
        6.0
        >>> spec = parse_spec({"requirements": {"delay_margin_steps": 2.0}})
        >>> EnvelopeRequirements.from_spec(spec).delay_margin_steps
        2.0
        """
        req = spec.requirements
        return cls(
            min_damping_ratio=float(req.min_damping_ratio),
            gain_margin_db=float(req.gain_margin_db),
            phase_margin_deg=float(req.phase_margin_deg),
            delay_margin_steps=float(req.delay_margin_steps),
            sensitivity_peak_db=float(req.sensitivity_peak_db),
            disk_margin_db=None if req.disk_margin_db is None else float(req.disk_margin_db),
        )


@dataclasses.dataclass(frozen=True, eq=False)
class EnvelopePoint:
    """One certified speed of the envelope.

    Attributes
    ----------
    speed_m_s : float
    certificate : Certificate
    band : int
        The band of a banded law flown there (0 otherwise).
    modes_s : ndarray, complex
        The tracked closed-loop modes ``s`` [1/s].
    vectors : ndarray, shape (n_track, n_modes), complex
        Their unit eigenvectors' tracked part.
    role : str
        ``grid``, ``design``, ``band_edge``, ``schedule``, ``refined`` or ``bisection``.
    core : ndarray of bool, shape (n_modes,) or None
        The modes that must continue (a wing model's n_q of largest structural share below
        the Nyquist frequency; the others, chosen by the share threshold, may enter or leave
        the selection).
    """

    speed_m_s: float
    certificate: object
    band: int
    modes_s: np.ndarray
    vectors: np.ndarray
    role: str = "grid"
    core: np.ndarray | None = None


def _margin_shortfalls(cert, req: EnvelopeRequirements) -> list[str]:
    """The loop-at-a-time margins of one certificate below their requirement."""
    out = []
    if not cert.gain_margin_db >= req.gain_margin_db:
        out.append("gain_margin_db")
    if not cert.phase_margin_deg >= req.phase_margin_deg:
        out.append("phase_margin_deg")
    if not cert.delay_margin_steps >= req.delay_margin_steps:
        out.append("delay_margin_steps")
    for m in cert.sensor_margins:
        gm = min(m["gain_margin_high_db"], -m["gain_margin_low_db"])
        if not gm >= req.gain_margin_db:
            out.append(f"sensor_gain_margin_db ({m['sensor']})")
        if not m["phase_margin_deg"] >= req.phase_margin_deg:
            out.append(f"sensor_phase_margin_deg ({m['sensor']})")
    return out


def _unstable(cert) -> bool:
    return not cert.spectral_radius < 1.0


def _robust_ok(cert, req) -> bool:
    return bool(cert.stable) and not _margin_shortfalls(cert, req)


def _num(x):
    x = float(x)
    return x if math.isfinite(x) else (None if math.isnan(x) else str(x))


@dataclasses.dataclass(frozen=True, eq=False)
class EnvelopeCertificate:
    """The envelope certificate (see the module notes).

    Attributes
    ----------
    v_min_m_s, v_max_m_s : float
    points : tuple of EnvelopePoint
        Increasing speed.
    requirements : EnvelopeRequirements
    absolute_flutter_speed_m_s : float or None
        First closed-loop instability (bisected); None: stable up to ``v_max_m_s``.
    robust_flutter_speed_m_s : float or None
        First speed at which a loop-at-a-time margin falls below its requirement or the loop
        is not stable (bisected); None: none up to ``v_max_m_s``.
    unresolved_m_s : tuple of (float, float)
        Intervals still not continuous at the smallest spacing.
    design_speeds_m_s, band_edges_m_s : tuple of float
    notes : tuple of str
    seconds : float
    """

    v_min_m_s: float
    v_max_m_s: float
    points: tuple
    requirements: EnvelopeRequirements
    absolute_flutter_speed_m_s: float | None
    robust_flutter_speed_m_s: float | None
    unresolved_m_s: tuple = ()
    design_speeds_m_s: tuple = ()
    band_edges_m_s: tuple = ()
    notes: tuple = ()
    seconds: float = 0.0
    #: the loop at the actuator at the worst gain margin's speed: ``speed_m_s``,
    #: ``omega_rad_s``, ``L`` (complex), ``disk_margin`` (None: not computed)
    loop: dict | None = None

    @property
    def speeds_m_s(self) -> np.ndarray:
        return np.array([p.speed_m_s for p in self.points])

    @property
    def min_damping_ratio(self) -> np.ndarray:
        """Every-mode minimum damping ratio at each point."""
        return np.array([p.certificate.min_damping_ratio for p in self.points])

    @property
    def unstable_speeds_m_s(self) -> np.ndarray:
        return np.array([p.speed_m_s for p in self.points if _unstable(p.certificate)])

    def worst(self) -> dict:
        """Each margin's worst value over the stable points and where it occurs.

        Returns
        -------
        dict
            ``name -> (value, speed_m_s)``: ``min_damping_ratio`` (every point),
            ``gain_margin_db``, ``phase_margin_deg``, ``disk_margin_db`` (the balanced disk's
            gain margin at the actuator), ``multiloop_disk_margin_db`` (the multiloop disk's
            at the sensors), ``delay_margin_ms``, ``delay_margin_steps`` (smallest) and
            ``sensitivity_peak_db`` (largest); ``(nan, nan)`` when no point is stable.

        Examples
        --------
        >>> from aeroservo.verify.envelope import EnvelopeCertificate, EnvelopeRequirements
        >>> EnvelopeCertificate(1.0, 2.0, (), EnvelopeRequirements(), None, None).worst()[
        ...     "gain_margin_db"]
        (nan, nan)
        """
        stable = [p for p in self.points if p.certificate.stable]
        get = {
            "gain_margin_db": (lambda c: c.gain_margin_db, min),
            "phase_margin_deg": (lambda c: c.phase_margin_deg, min),
            "disk_margin_db": (lambda c: c.disk_gain_margin_db, min),
            "multiloop_disk_margin_db": (lambda c: c.multiloop_disk_gain_margin_db, min),
            "delay_margin_ms": (lambda c: c.delay_margin_ms, min),
            "delay_margin_steps": (lambda c: c.delay_margin_steps, min),
            "sensitivity_peak_db": (lambda c: c.sensitivity_peak_db, max),
        }
        out = {}
        for name, (f, pick) in get.items():
            if not stable:
                out[name] = (math.nan, math.nan)
                continue
            p = pick(stable, key=lambda p, f=f: f(p.certificate))
            out[name] = (float(f(p.certificate)), p.speed_m_s)
        if self.points:
            p = min(self.points, key=lambda p: p.certificate.min_damping_ratio)
            out["min_damping_ratio"] = (float(p.certificate.min_damping_ratio), p.speed_m_s)
        else:
            out["min_damping_ratio"] = (math.nan, math.nan)
        return out

    @property
    def failures(self) -> list[str]:
        """The requirements not met anywhere in the envelope (named).

        Examples
        --------
        >>> from aeroservo.verify.envelope import EnvelopeCertificate, EnvelopeRequirements
        >>> EnvelopeCertificate(1.0, 2.0, (), EnvelopeRequirements(), 1.5, 1.4).failures[:1]
        ['stability (absolute flutter speed 1.5 m/s inside the envelope)']
        """
        req, out = self.requirements, []
        if self.absolute_flutter_speed_m_s is not None:
            out.append(
                f"stability (absolute flutter speed {self.absolute_flutter_speed_m_s:.1f} m/s "
                "inside the envelope)"
            )
        if any(not p.certificate.stability_agrees for p in self.points):
            out.append("stability_agrees (eigenvalue and Nyquist counts differ)")
        if self.unresolved_m_s:
            out.append("eigenvalue_continuity (branches not tracked across an interval)")
        worst = self.worst()
        if not worst["min_damping_ratio"][0] >= req.min_damping_ratio:
            out.append("min_damping_ratio")
        names = []
        for p in self.points:
            if p.certificate.stable:
                names += [n for n in _margin_shortfalls(p.certificate, req) if n not in names]
        out += names
        if worst["sensitivity_peak_db"][0] > req.sensitivity_peak_db:
            out.append("sensitivity_peak_db")
        if req.disk_margin_db is not None and not (
            worst["multiloop_disk_margin_db"][0] >= req.disk_margin_db
        ):
            out.append("disk_margin_db (multiloop at the sensors)")
        return out

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_json(self) -> dict:
        """``passed``, ``envelope`` {...}, ``margins`` {...} (worst over the envelope, with
        ``where_m_s``), ``failures`` and the per-point rows (the CLI's JSON).

        Examples
        --------
        >>> from aeroservo.verify.envelope import EnvelopeCertificate, EnvelopeRequirements

        An envelope with no certified point does not pass (its damping is not known):

        >>> out = EnvelopeCertificate(1.0, 2.0, (), EnvelopeRequirements(), None, None).to_json()
        >>> out["passed"], out["envelope"]["absolute_flutter_speed_m_s"], out["failures"]
        (False, None, ['min_damping_ratio'])
        """
        worst = self.worst()
        keys = (
            "gain_margin_db",
            "phase_margin_deg",
            "disk_margin_db",
            "multiloop_disk_margin_db",
            "delay_margin_ms",
            "sensitivity_peak_db",
        )
        return {
            "passed": self.passed,
            "envelope": {
                "v_min_m_s": self.v_min_m_s,
                "v_max_m_s": self.v_max_m_s,
                "speeds_m_s": self.speeds_m_s.tolist(),
                "min_damping_ratio": [_num(z) for z in self.min_damping_ratio],
                "absolute_flutter_speed_m_s": self.absolute_flutter_speed_m_s,
                "robust_flutter_speed_m_s": self.robust_flutter_speed_m_s,
                "unstable_speeds_m_s": self.unstable_speeds_m_s.tolist(),
                "unresolved_m_s": [list(i) for i in self.unresolved_m_s],
                "design_speeds_m_s": list(self.design_speeds_m_s),
                "band_edges_m_s": list(self.band_edges_m_s),
                "min_damping_where_m_s": _num(worst["min_damping_ratio"][1]),
                "seconds": self.seconds,
            },
            "margins": {k: _num(worst[k][0]) for k in keys}
            | {"where_m_s": {k: _num(worst[k][1]) for k in keys}},
            "requirements": dataclasses.asdict(self.requirements),
            "failures": self.failures,
            "notes": list(self.notes),
            "points": [
                {"role": p.role, "band": p.band}
                | p.certificate.to_json()
                | {"eigenvalue_method": p.certificate.eigenvalue_method}
                for p in self.points
            ],
        }


def law_speeds(law) -> tuple[tuple, tuple]:
    """The speeds a law itself names: its gain-schedule points and its band edges [m/s].

    Examples
    --------
    >>> from aeroservo.controllers import SpeedBands, StaticOutputFeedback
    >>> a = StaticOutputFeedback(["twist_rate_rad_s"], [[0.1]])
    >>> law_speeds(SpeedBands((a, a), (90.0,)))
    ((), (90.0,))
    """
    edges = tuple(float(e) for e in getattr(law, "edges_m_s", ()))
    schedule = set()
    for sub in getattr(law, "laws", (law,)):
        points = getattr(sub, "schedule_speeds_m_s", None)
        schedule.update(float(v) for v in (() if points is None else points))
    return tuple(sorted(schedule)), edges


def default_envelope(spec, flutter_m_s: float, limit_m_s: float | None, design_speeds=None):
    """The default envelope: the spec's design range (or the design's speeds) widened by
    :data:`CS25_WIDENING` above, its top cut to the divergence-bounded limit.

    Parameters
    ----------
    spec : DesignSpec
    flutter_m_s : float
        The wing's open-loop flutter speed (or its estimate) [m/s].
    limit_m_s : float or None
        Divergence-bounded limit (:func:`aeroservo.workflows.envelope.speed_limit`) [m/s].
    design_speeds : sequence of float, optional
        The design's speeds (a controller file's record), else the spec's range.

    Returns
    -------
    v_min, v_max : float
    note : str or None
        The cut, said.

    Examples
    --------
    >>> from aeroservo.design.spec import load_spec
    >>> from aeroservo.verify.envelope import default_envelope
    >>> default_envelope(load_spec("velocity-multipoint"), 81.2, 190.0)   # 60 .. 1.15 x 130
    (60.0, 149.4, None)
    >>> default_envelope(load_spec("velocity-multipoint"), 81.2, 140.0)[2]
    'envelope top 149.4 m/s (1.15 x the design range) cut to the divergence-bounded limit
    140.0 m/s'
    """
    if design_speeds:
        lo, hi = float(min(design_speeds)), float(max(design_speeds))
    elif spec.speeds.speeds_m_s:
        lo, hi = float(min(spec.speeds.speeds_m_s)), float(max(spec.speeds.speeds_m_s))
    else:
        lo = spec.speeds.lowest_m_s(flutter_m_s)
        hi = round(spec.speeds.max_flutter_ratio * flutter_m_s, 1)
    top = round(CS25_WIDENING * hi, 1)
    if limit_m_s is not None and top > limit_m_s:
        return (
            lo,
            float(limit_m_s),
            f"envelope top {top:.1f} m/s ({CS25_WIDENING:g} x the design range) cut to the "
            f"divergence-bounded limit {limit_m_s:.1f} m/s",
        )
    return lo, top, None


class _Points:
    """Certified points by speed: the model, the loop as flown, the certificate."""

    def __init__(self, case, law, model_at, actuator, trim, track: bool = True):
        from aeroservo.controllers import Actuator

        self.case, self.law, self.trim, self.track = case, law, trim, track
        self.model_at = model_at if model_at is not None else self._linearise
        if actuator is None and case is not None:
            from aeroservo.verify.surfaces import primary_surface

            surface = primary_surface(case)  # [aileron]: the aileron, as before
            actuator = Actuator(
                max_deflection_rad=math.radians(surface.max_deflection_deg),
                max_rate_rad_s=math.radians(surface.max_rate_deg_s),
            )
        self.actuator = actuator or Actuator()
        self.points: dict[float, EnvelopePoint] = {}
        self.alphas: dict[float, float] = {}

    def _linearise(self, speed_m_s: float):
        from aeroservo.errors import DivergenceError
        from aeroservo.linear import linearize

        if self.alphas:
            near = min(self.alphas, key=lambda v: abs(v - speed_m_s))
            guess = self.alphas[near] * (near / speed_m_s) ** 2
        else:
            guess = self.trim.first_guess_rad()
        try:
            model = linearize(self.case, speed_m_s=speed_m_s, **self.trim.trim_kwargs(guess))
        except DivergenceError:  # the trim's second probe left the model's range: start lower
            lower = self.trim.trim_kwargs(guess - math.radians(0.5))
            model = linearize(self.case, speed_m_s=speed_m_s, **lower)
        self.alphas[speed_m_s] = float(model.operating_point["alpha_rad"])
        return model

    def band(self, speed_m_s: float) -> int:
        return self.law.band_index(speed_m_s) if hasattr(self.law, "band_index") else 0

    def at(self, speed_m_s: float, role: str = "grid") -> EnvelopePoint:
        v = float(speed_m_s)
        if v not in self.points:
            self.points[v] = self._certify(v, role)
        return self.points[v]

    def _loop(self, v: float):
        """``(model, plant, controller realisation, closed-loop A)`` at ``v``."""
        from aeroservo.controllers import close_loop
        from aeroservo.design.plant import design_plant

        model = self.model_at(v)
        system = getattr(model, "system", model)
        outputs = list(system.output_labels)
        scale = signals.TIP_TWIST if signals.TIP_TWIST in outputs else outputs[0]
        plant = design_plant(
            system,
            self.law.sensors,
            {scale: math.radians(1.0)},
            max_deflection_rad=self.actuator.max_deflection_rad,
            max_rate_rad_s=self.actuator.max_rate_rad_s,
            actuator=self.actuator,
            speed_m_s=v,
        )
        loop = close_loop(system, self.law, speed_m_s=v, actuator=self.actuator)
        flown = self.law.for_march(speed_m_s=v, dt_s=plant.dt_s)
        return model, plant, flown.realisation(), np.asarray(loop.A)

    def _certify(self, v: float, role: str) -> EnvelopePoint:
        from aeroservo.design.certificate import certify

        model, plant, controller, A_cl = self._loop(v)
        select, seen = _selector(model, self.case, v, plant.dt_s)
        cert = certify(
            plant,
            controller,
            select_modes=select,
            closed_loop_A=A_cl,
            spectrum_start=self._spectrum_start(v, A_cl.shape[0]),
        )
        modes, vectors, core = seen["track"]
        return EnvelopePoint(v, cert, self.band(v), modes, vectors, role, core)

    def _spectrum_start(self, v: float, n: int) -> np.ndarray | None:
        """The closed-loop eigenvectors of the nearest point already certified (of the same
        order): the start the certificate continues its outer eigenvalues from (it proves
        them by the argument principle, or finds them by Arnoldi). The sample's own loop at
        another speed, never another model's. None when not tracking."""
        if not self.track:
            return None
        near = [
            p
            for p in self.points.values()
            if p.certificate.outer_pairs is not None and p.certificate.outer_pairs[1].shape[0] == n
        ]
        if not near:
            return np.zeros((n, 0), dtype=complex)
        p = min(near, key=lambda p: abs(p.speed_m_s - v))
        return p.certificate.outer_pairs[1]

    def frequency_response(self, v: float) -> dict:
        """The loop at the actuator at ``v`` on the certificate's refined frequency grid."""
        from aeroservo.design.certificate import analyse_loop, sensor_response

        _, plant, controller, _ = self._loop(v)
        loop = analyse_loop(sensor_response(plant), controller)
        return {
            "speed_m_s": v,
            "omega_rad_s": np.asarray(loop.omega_rad_s),
            "L": np.asarray(loop.L),
            "disk_margin": float(loop.disk_margin),
        }


def _selector(model, case, speed_m_s: float, dt_s: float):
    """The certificate's mode selector, keeping what it saw: the tracked modes ``s`` and the
    unit eigenvectors' tracked part (``q, qdot`` of a LinearModel, else the wing states)."""
    from aeroservo.aeroelastic.velocity_locus import structural_mode_mask
    from aeroservo.workflows.stages import MIN_STRUCTURAL_SHARE

    seen = {}
    labelled = hasattr(model, "structural_slice") and case is not None

    def select(z, V):
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.log(np.asarray(z, dtype=complex)) / dt_s
        if labelled:
            labels = list(model.system.state_labels)
            circ = math.pi * speed_m_s * case.geometry.root_chord_m
            mask = structural_mode_mask(
                z, V, labels, model.n_q, circ, min_share=MIN_STRUCTURAL_SHARE
            )
            core = structural_mode_mask(z, V, labels, model.n_q, circ)
            # a pole beyond the Nyquist frequency (|s| > pi/dt: z near 0, gone within a
            # step) is no resolvable mode of the sampled model: its direction is not tracked
            core = (core & (np.abs(s) < math.pi / dt_s))[mask]
            rows = V[model.structural_slice()]
        else:
            mask = (np.abs(s) <= 0.2 * math.pi / dt_s) & (np.asarray(z).imag >= 0)
            core = np.ones(int(mask.sum()), dtype=bool)
            rows = V
        W = rows[:, mask]
        W = W / np.maximum(np.linalg.norm(W, axis=0), 1e-300)
        seen["track"] = (s[mask], W, core)
        return mask

    return select, seen


def _matched(a: EnvelopePoint, b: EnvelopePoint) -> bool:
    """Each core mode of ``a`` has its own partner among ``b``'s selection (the assignment of
    largest total overlap of the core modes alone, so a weakly structural pole of ``a``
    never takes a core mode's partner), the overlap at least :data:`MIN_OVERLAP`."""
    core = np.ones(a.vectors.shape[1], dtype=bool) if a.core is None else a.core
    if not core.any():
        return True
    if b.vectors.shape[1] < int(core.sum()):
        return False
    overlap = np.abs(a.vectors[:, core].conj().T @ b.vectors)
    rows, cols = scipy.optimize.linear_sum_assignment(-overlap)
    return bool(rows.size == core.sum() and np.min(overlap[rows, cols]) >= MIN_OVERLAP)


def _continuous(a: EnvelopePoint, b: EnvelopePoint) -> bool:
    """The core modes of each end continue into the other's selection (:func:`_matched`)."""
    return _matched(a, b) and _matched(b, a)


def _split(a: EnvelopePoint, b: EnvelopePoint) -> bool:
    """Whether the interval ``[a, b]`` must be halved (see the module notes): not where both
    ends are unstable (nothing there can pass; the first instability is bisected)."""
    ca, cb = a.certificate, b.certificate
    if _unstable(ca) and _unstable(cb):
        return False
    if abs(ca.min_damping_ratio - cb.min_damping_ratio) > MAX_DAMPING_STEP:
        return True
    ga, gb = ca.gain_margin_db, cb.gain_margin_db
    both_stable = ca.stable and cb.stable
    if (
        both_stable
        and math.isfinite(ga)
        and math.isfinite(gb)
        and abs(ga - gb) > MAX_MARGIN_STEP_DB
    ):
        return True
    return not _continuous(a, b)


def _initial_grid(v_min, v_max, fixed) -> list[float]:
    """The fixed speeds and the ends, filled geometrically to at most
    :data:`MAX_SPACING_FRACTION` x V apart."""
    knots = []
    for v in sorted({v_min, v_max, *(v for v in fixed if v_min <= v <= v_max)}):
        if not knots or v - knots[-1] > KNOT_RTOL * v:  # one speed given twice in rounding
            knots.append(v)
    grid = [knots[0]]
    for a, b in zip(knots[:-1], knots[1:], strict=True):
        n = max(1, math.ceil(math.log(b / a) / math.log1p(MAX_SPACING_FRACTION) - 1e-9))
        grid += [float(x) for x in np.geomspace(a, b, n + 1)[1:]]
    return grid


def _refine(pts: _Points, grid: list[float]) -> tuple:
    """Halve the intervals that need it (module notes, 2); the unresolved ones."""
    speeds = sorted(grid)
    for _ in range(64):
        new = []
        for a, b in zip(speeds[:-1], speeds[1:], strict=True):
            pa, pb = pts.at(a), pts.at(b)
            if pa.band != pb.band or b - a <= MIN_SPACING_FRACTION * b:
                continue
            if _split(pa, pb):
                new.append(0.5 * (a + b))
        if not new or len(pts.points) + len(new) > MAX_POINTS:
            break
        for v in new:
            pts.at(v, "refined")
        speeds = sorted(speeds + new)
    unresolved = tuple(
        (a, b)
        for a, b in zip(speeds[:-1], speeds[1:], strict=True)
        if pts.at(a).band == pts.at(b).band
        and not (_unstable(pts.at(a).certificate) and _unstable(pts.at(b).certificate))
        and not _continuous(pts.at(a), pts.at(b))
    )
    return speeds, unresolved


def _first(pts: _Points, speeds, bad, tol_m_s: float) -> float | None:
    """The first speed where ``bad(certificate)`` holds, bisected between the grid points
    that bracket it (the lowest speed if it holds there; None if nowhere)."""
    flags = [bad(pts.at(v).certificate) for v in speeds]
    if not any(flags):
        return None
    k = flags.index(True)
    if k == 0:
        return float(speeds[0])
    lo, hi = float(speeds[k - 1]), float(speeds[k])
    if pts.band(lo) != pts.band(hi):  # the law switches at the edge: the edge is the speed
        return hi
    while hi - lo > tol_m_s:
        mid = 0.5 * (lo + hi)
        if bad(pts.at(mid, "bisection").certificate):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def certify_envelope(
    case,
    controller,
    v_min_m_s: float,
    v_max_m_s: float,
    *,
    model_at=None,
    design_speeds_m_s=(),
    requirements: EnvelopeRequirements | None = None,
    trim=None,
    actuator=None,
    speed_tol_m_s: float = 0.2,
    progress=None,
    loop_response: bool = True,
    track_spectrum: bool = True,
) -> EnvelopeCertificate:
    """Certify a controller on full-order linear closed loops over ``[v_min, v_max]`` (see
    the module notes).

    Parameters
    ----------
    case : WingCase or None
        The wing (its trim, aileron limits and chord); None only with ``model_at``.
    controller : aeroservo.controllers.Controller
        Flown as the march flies it (schedules interpolated, bands switched).
    v_min_m_s, v_max_m_s : float
        The envelope [m/s], ``0 < v_min < v_max``.
    model_at : callable, optional
        ``model_at(speed_m_s)`` -> the full-order discrete wing model there
        (``LinearModel`` or ``control.StateSpace``). Default: linearise ``case`` at ``trim``.
    design_speeds_m_s : sequence of float
        Design points, put on the grid.
    requirements : EnvelopeRequirements, optional
    trim : aeroservo.design.spec.Trim, optional
        Default: the case's (``Trim().for_case(case)``).
    actuator : aeroservo.controllers.Actuator, optional
        Default: the limits of the case's primary surface (the aileron, or the first of its
        ``[[control_surfaces]]``), ideal dynamics (the design chain's).
    speed_tol_m_s : float
        Bisection tolerance of the flutter speeds [m/s].
    progress : callable, optional
        ``progress("envelope", points_done, points_planned)``.
    loop_response : bool
        Keep the loop at the actuator at the speed of the worst gain margin (for the
        report's Bode, Nyquist and Nichols; one more model there).
    track_spectrum : bool
        Continue each point's outer closed-loop eigenvalues from the nearest point already
        certified (``certify(..., spectrum_start=)``: Rayleigh-Ritz and Newton, kept only
        when the argument principle counts exactly them outside the circle, else Arnoldi as
        without it); the per-point rows' ``eigenvalue_method`` says which (``tracked``,
        ``arnoldi``, ``dense``). False: Arnoldi at every point.

    Returns
    -------
    EnvelopeCertificate

    Examples
    --------
    The toy torsion mode with a small twist-rate gain, constant in speed:

    >>> from aeroservo.controllers import StaticOutputFeedback
    >>> from aeroservo.design.plant import torsion_mode_model
    >>> from aeroservo.verify.envelope import EnvelopeRequirements, certify_envelope
    >>> law = StaticOutputFeedback(["twist_rate_rad_s"], [[0.05]])
    >>> env = certify_envelope(None, law, 50.0, 60.0, model_at=lambda v: torsion_mode_model(),
    ...                        requirements=EnvelopeRequirements(min_damping_ratio=0.02))
    >>> env.passed, env.absolute_flutter_speed_m_s, len(env.points)
    (True, None, 5)
    """
    from aeroservo.design.spec import Trim

    t0 = time.perf_counter()
    lo, hi = float(v_min_m_s), float(v_max_m_s)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise CaseError(
            f"envelope = {v_min_m_s!r}:{v_max_m_s!r}: need finite speeds 0 < VMIN < VMAX [m/s]"
        )
    if case is None and model_at is None:
        raise CaseError("certify_envelope: case is None: give a case or model_at")
    if not (math.isfinite(speed_tol_m_s) and speed_tol_m_s > 0):
        raise CaseError(f"speed_tol_m_s = {speed_tol_m_s!r}: must be finite and > 0 [m/s]")
    req = requirements or EnvelopeRequirements()
    if trim is None and case is not None:
        trim = Trim().for_case(case)
    pts = _Points(case, controller, model_at, actuator, trim, track=track_spectrum)
    schedule, edges = law_speeds(controller)
    design = tuple(sorted(float(v) for v in design_speeds_m_s))
    below = [e * (1.0 - 1e-9) for e in edges]
    grid = _initial_grid(lo, hi, (*design, *schedule, *edges, *below))
    roles = {v: "design" for v in design} | {v: "schedule" for v in schedule}
    roles |= {v: "band_edge" for v in (*edges, *below)}
    for k, v in enumerate(grid):
        pts.at(v, roles.get(v, "grid"))
        if progress is not None:
            progress("envelope", k + 1, len(grid))
    speeds, unresolved = _refine(pts, grid)
    absolute = _first(pts, speeds, _unstable, speed_tol_m_s)
    robust = _first(pts, speeds, lambda c: not _robust_ok(c, req), speed_tol_m_s)
    notes = []
    if len(pts.points) >= MAX_POINTS:
        notes.append(f"refinement stopped at {MAX_POINTS} points")
    loop = None
    if loop_response:
        stable = [p for p in pts.points.values() if p.certificate.stable]
        worst = min(stable or pts.points.values(), key=lambda p: p.certificate.gain_margin_db)
        loop = pts.frequency_response(worst.speed_m_s)
    return EnvelopeCertificate(
        lo,
        hi,
        tuple(pts.points[v] for v in sorted(pts.points)),
        req,
        absolute,
        robust,
        unresolved,
        tuple(v for v in design if lo <= v <= hi),
        tuple(e for e in edges if lo <= e <= hi),
        tuple(notes),
        time.perf_counter() - t0,
        loop,
    )


def envelope_defaults(case, record: dict, *, estimate=None) -> dict:
    """What an envelope certificate flies when the user gives no envelope: read from a
    controller file's ``design`` record, else from the wing itself (no thesis number).

    With a record: its spec's trim and requirements, its design speeds, and the envelope
    :func:`default_envelope` of them (the open-loop flutter speed the record holds). Without:
    the default spec's (``parse_spec({})``) range and requirements relative to the wing's
    strip-theory p-k flutter estimate, the case's trim (``flight.trim_lift_N``, else the fixed
    0 deg). Both cut to the divergence-bounded limit.

    Parameters
    ----------
    case : WingCase
    record : dict
        The controller file's ``design`` entry (``{}`` without one).
    estimate : WingEstimate, optional
        :func:`aeroservo.workflows.envelope.wing_estimate` of the case (computed here when
        needed and not given).

    Returns
    -------
    dict
        ``v_min_m_s``, ``v_max_m_s``, ``design_speeds_m_s``, ``trim`` (Trim),
        ``requirements`` (EnvelopeRequirements), ``notes`` (list of str), ``estimate``.

    Examples
    --------
    >>> from aeroservo.config import load_case
    >>> from aeroservo.verify.envelope import envelope_defaults
    >>> from aeroservo.workflows.envelope import WingEstimate
    >>> d = envelope_defaults(load_case("luton1991"), {},
    ...                       estimate=WingEstimate(75.8, 19.3, 183.5, 196.0))
    >>> d["v_min_m_s"], d["v_max_m_s"], d["trim"].lift_N   # 0.739 x 75.8 .. 1.15 x 1.6 x 75.8
    (56.0, 139.5, 7819.0)
    """
    from aeroservo.design.spec import Trim, parse_spec
    from aeroservo.workflows.envelope import speed_limit, wing_estimate

    spec = parse_spec(record["spec"]) if record.get("spec") else parse_spec({})
    results = record.get("results") or {}
    flutter = results.get("open_loop_flutter_speed_m_s")
    if estimate is None:
        estimate = wing_estimate(case, flutter=flutter is None)
    notes = []
    if flutter is None:
        flutter = estimate.pk_flutter_speed_m_s
        if flutter is None:
            raise CaseError(
                "envelope: the wing's p-k estimate finds no flutter below divergence and the "
                "controller file has no design record: give --envelope VMIN:VMAX [m/s]"
            )
        notes.append(f"envelope relative to the p-k flutter estimate {flutter:.1f} m/s")
    limit = results.get("speed_limit_m_s") or speed_limit(spec, estimate.divergence_speed_m_s)
    design = [float(v) for v in results.get("design_speeds_m_s") or ()]
    lo, hi, cut = default_envelope(spec, float(flutter), limit, design)
    if cut:
        notes.append(cut)
    return {
        "v_min_m_s": lo,
        "v_max_m_s": hi,
        "design_speeds_m_s": design,
        "trim": spec.trim.for_case(case) if record.get("spec") else Trim().for_case(case),
        "requirements": EnvelopeRequirements.from_spec(spec),
        "notes": notes,
        "estimate": estimate,
    }
