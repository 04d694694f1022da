r"""Certificate of a designed controller on one (full-order) design plant.

After any synthesis the loop is closed on the **full-order** plant (the same closed-loop
formula as the synthesis, :func:`aeroservo.design.closed_loop.closed_loop_matrices`) and
checked with exact numbers:

- the closed-loop eigenvalues, the spectral radius, ``s = ln z / dt`` and the damping ratio
  ``zeta = -Re s / |s|``: every eigenvalue (dense LAPACK), or, for a loop of at least
  :data:`ARNOLDI_MIN_STATES` states mostly shift registers (a UVLM wing), those outside a
  circle ``|z| = r``: the :data:`ARNOLDI_EIGENVALUES` largest in modulus by Arnoldi
  (sparse, ARPACK), ``r`` in a gap of their moduli, and the number outside ``r`` confirmed
  by the argument principle on ``det S(z)`` of the similarity ``diag(r^depth) A / r``
  (copies eliminated, as in the response), else the dense solve. Every eigenvalue outside
  ``r`` is then found, so the spectral radius and the unstable count are those of the
  whole spectrum. Without a selector ``r`` lies inside the default band's disk, so the band
  is complete. With one, the aeroelastic modes are chosen among the eigenvalues outside
  ``r``, and the answer is kept only when the least damping of the chosen modes is at most
  :func:`inner_damping_bound` ``(r) = -ln r / hypot(ln r, pi)`` (0.035 at the demo's
  ``r`` = 0.898), the least damping any eigenvalue inside ``r`` can have: then no mode
  inside can hold the every-mode minimum, else the dense solve (``eigenvalue_method`` says
  which). Given a neighbouring loop's eigenvectors (``spectrum_start``: the envelope's
  previous speed), the outer eigenpairs are first continued from them instead of Arnoldi
  (Rayleigh-Ritz on their span, then Newton on the bordered system ``S(z) x = 0`` of the
  copies-eliminated characteristic matrix, :meth:`aeroservo.lti.frequency.ChainResponse.eigenpair`)
  and kept under the same two proofs (the gap, the argument-principle count equal to the
  number found outside ``r``, each residual at rounding level), else Arnoldi
  (``"tracked"`` or ``"arnoldi"``). The selection itself is a ranking over its candidates
  (the wing chain's ``structural_mode_mask``); that the modes it picks outside ``r`` among
  every eigenvalue are exactly those it picks among the outer ones, and that the flutter
  branch is among them, is checked on every benchmark wing
  (tests/design/test_certificate_selection.py), not proven: the wing selector also admits
  deeply damped roots inside ``r`` (zeta 0.53 and more; on Goland's coarse loop at 133 m/s
  one of zeta 0.99 overlaps the open-loop flutter
  mode more than the lightly damped branch does, and a dense certificate reads that root as
  the flutter branch), which the outer path leaves out by construction;
- the aeroelastic modes, chosen by a caller's selector on the wing part of the eigenvectors
  (the wake roots are not aeroelastic), their minimum damping ratio, and the flutter branch
  (largest overlap of the structural part of the eigenvector with the open-loop flutter
  mode);
- classical margins with the loop broken at the actuator input, negative-feedback
  convention ``L = -K(z) G_yu(z)``: the Nyquist plot crosses the negative real axis at
  ``L = r < 0`` where the scaled loop ``1 + k L`` has a pole on the unit circle at
  ``k = -1/r``. The loop is stable at ``k = 1`` (the eigenvalues say so), and the number of
  unstable poles can change only at such ``k``, so the loop is stable exactly on
  ``(k_low, k_high)``, the nearest critical gains below and above 1: the two-sided gain
  margin (``k_low = 0`` for a stable open loop; ``k_low > 0`` above the flutter speed, where
  the open loop is unstable and the Nyquist criterion needs encirclements). The phase margin
  is the smallest rotation ``|180 deg + arg L|`` (wrapped to [0, 180]) that takes ``L`` to
  -1 at any unit-gain crossing;
- stability confirmed twice: the closed-loop eigenvalues outside the unit circle, and the
  discrete Nyquist count ``Z = P - W(1 + L)`` (``W``: counter-clockwise winding of ``1 + L``
  on the unit circle; ``P``: the open-loop poles outside it, the plant's from the argument
  principle on its characteristic phase, the controller's from its eigenvalues); ``stable``
  needs both to say 0 (a disagreement is a failure, ``stability_agrees``);
- disk margins (balanced, skew 0, the formula of ``control.disk_margins``), refined at the
  minimum by Brent's method between the grid's neighbours; the delay margin
  ``((arg L + pi) mod 2 pi) / omega_c`` at the gain crossovers [ms, and in controller
  steps]; the peaks of ``|S|``, ``|T|``, ``||K S||``; and the same margins with the loop
  broken at each sensor, the others closed (``L_j = -K_j G_j / (1 + L + K_j G_j)``, loop-at-a-time).

The frequency grid is log-spaced from ``1e-2`` rad/s to ``pi/dt`` with omega = 0 and the
Nyquist frequency added; each interval is halved while the plant's characteristic phase,
the controller's or ``arg(1 + L)`` moves more than 45 deg across it, so a lightly damped
pole's resonance is never stepped over and the winding numbers are exact. Crossings are
bracketed on that grid and refined by Brent's method on the frequency response (1e-10
relative in omega), the extrema (disk margins, peaks) by Brent's minimisation to
:data:`EXTREMUM_XTOL` seeded with the grid's three points around each; no search evaluates
again what the grid or an earlier step gave (a bracket's ends, the root returned). The
plant's response comes once per plant and is reused by every
loop, margin and sensitivity: for a UVLM model, whose state is 91 % shift register (the
wake rows, the near-wake history, G_(k-2)), the copies are eliminated exactly and each
frequency is one LU of the ~110 kept states (:class:`aeroservo.lti.frequency.ChainResponse`,
no factorisation of the 1167-state matrix); otherwise one Schur form
(:class:`aeroservo.lti.frequency.SchurResponse`). Only the command-to-sensors column is
computed; every loop of the certificate is an algebraic function of it and the controller.
The closed-loop eigenvalues of a UVLM loop cost one sparse Arnoldi run and one count
(about 0.7 CPU s at 1166 states, against 1.4-1.6 s for the dense eigen-decomposition:
``benchmarks/certificate.py`` on the demo's four plants, CPU median 2.77 -> 1.38 s per
certificate, back to back at load 11-14 on 2 cores, 2026-12-25). The frequency responses:
about 550 grid frequencies per certificate and 285 single-frequency evaluations by the
searches (520 with scipy's bounded Brent and fresh bracket ends), each one LU of ``S(z)``
(~0.2 ms) and its assembly (the wake's coupling grouped by depth pattern, zeros skipped:
0.09 ms per frequency in blocks of 32, 0.22 ms for one alone, 0.53 ms before): CPU
median 1.23-1.38 -> 0.84-0.90 s per certificate, three pairs back to back at load 0.9-3.4,
numbers equal to 1.6e-12 relative.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import control as ct
import numpy as np
import scipy.optimize
import scipy.sparse
import scipy.sparse.linalg

from aeroservo.design.closed_loop import closed_loop_matrices
from aeroservo.lti.frequency import (
    CHAIN_SHARE,
    ChainResponse,
    SchurResponse,
    copy_chains,
    plant_response,
)
from aeroservo.lti.multiloop import (
    MultiloopDiskMargin,
    disk_numbers,
    input_disk_margin,
    multiloop_disk_margin,
)
from aeroservo.lti.tracking import damping_ratio

__all__ = [
    "ARNOLDI_EIGENVALUES",
    "ARNOLDI_MIN_STATES",
    "BASE_GRID_POINTS",
    "COUNT_GRID_POINTS",
    "EXTREMUM_XTOL",
    "MAX_PHASE_STEP_RAD",
    "MAX_REFINEMENTS",
    "Certificate",
    "LoopAnalysis",
    "analyse_loop",
    "analyse_surfaces",
    "input_loops",
    "certify",
    "inner_damping_bound",
    "loop_at_actuator",
    "loop_crossings",
    "loop_margins",
    "loop_response",
    "sensor_loop_margins",
    "sensor_response",
]


@dataclasses.dataclass(frozen=True, eq=False)
class Certificate:
    """Exact numbers of one closed loop (see the module notes).

    Attributes
    ----------
    speed_m_s, dt_s : float
    stable : bool
    spectral_radius : float
    eigenvalues_z : ndarray, complex, the closed-loop eigenvalues: all of them, or every one
        outside a circle (the Arnoldi path of a shift-register loop; see the module notes)
    aeroelastic_s : ndarray, complex, the aeroelastic eigenvalues ``s`` [1/s]
    min_damping_ratio : float
        Of the aeroelastic modes.
    flutter_branch_damping_ratio, flutter_branch_frequency_rad_s : float
        NaN without a flutter reference.
    gain_margin_low_db, gain_margin_high_db : float
        ``20 log10 k_low`` (-inf: none) and ``20 log10 k_high`` (+inf: none).
    phase_margin_deg : float
    disk_margin, disk_gain_margin_db, disk_phase_margin_deg : float
        Balanced disk margin, refined at its minimum.
    eigenvalue_unstable_poles : int
        Closed-loop eigenvalues on or outside the unit circle.
    nyquist_unstable_poles, open_loop_unstable_poles : int or None
        The same count by the discrete Nyquist criterion, and the open-loop poles (plant
        and controller) outside the circle it counts against (None: not resolved).
    stability_agrees : bool
        The two counts agree; ``stable`` needs it (a disagreement is a failure).
    delay_margin_ms, delay_margin_steps : float
        Smallest extra loop delay reaching -1 at a gain crossover [ms], and in controller
        steps (inf: no crossover).
    sensitivity_peak_db, complementary_peak_db, control_sensitivity_peak_db : float
        Peaks of ``|S|``, ``|T|`` and ``||K S||`` [dB].
    sensor_margins : tuple of dict
        Per sensor (loop broken there, the others closed): ``sensor``,
        ``gain_margin_low_db``, ``gain_margin_high_db``, ``phase_margin_deg``,
        ``disk_margin``, ``delay_margin_ms``.
    eigenvalue_method : str
        ``"arnoldi"`` or ``"tracked"`` (the eigenvalues outside a circle, found by Arnoldi
        or continued from a neighbouring loop's, proven to hold every number above) or
        ``"dense"`` (every eigenvalue); see the module notes.
    eigenvalue_circle_radius : float
        Every closed-loop eigenvalue of larger modulus is in ``eigenvalues_z`` (0: all are).
    min_damping_exact : bool
        False when ``min_damping_ratio`` is a certified lower bound, not an eigenvalue's
        damping: a loop too large for a dense solve (at least :data:`DENSE_MAX_STATES`
        states), whose modes are chosen among the eigenvalues outside the circle only (a
        rank-based selector may then choose more than it would among all) and whose
        eigenvalues inside have at least :func:`inner_damping_bound` of its radius: the
        smaller of the two. ``least_found_damping_ratio`` is the least damped mode chosen.
    least_found_damping_ratio : float
        The least damping ratio among the chosen modes found (equal to
        ``min_damping_ratio`` when ``min_damping_exact``).
    multiloop_disk_margin, multiloop_disk_gain_margin_db, multiloop_disk_phase_margin_deg : float
        The balanced disk margin with the loop broken at every sensor at once, independent
        complex perturbations per channel (:func:`aeroservo.lti.multiloop.multiloop_disk_margin`:
        guaranteed, from the D-scaled upper bound of mu), and its simultaneous gain and phase
        margins [dB, deg].
    multiloop_disk_margin_upper : float
        A perturbation of this size destabilises the loop (from mu's lower bound): the true
        multiloop margin lies between the two.
    multiloop_disk_frequency_rad_s : float
        Where the multiloop margin is smallest.
    input_margins : tuple of dict
        A law on several surfaces: per surface input (loop broken there, the others closed)
        ``surface`` and the keys of ``sensor_margins``; the margins above are then the
        worst over the inputs. Empty for one surface.
    input_multiloop_disk_margin, input_multiloop_disk_gain_margin_db,
    input_multiloop_disk_phase_margin_deg, input_multiloop_disk_margin_upper,
    input_multiloop_disk_frequency_rad_s : float
        Several surfaces: the multiloop disk margin with every input broken at once
        (:func:`aeroservo.lti.multiloop.input_disk_margin`); NaN for one surface.
    """

    speed_m_s: float
    dt_s: float
    stable: bool
    spectral_radius: float
    eigenvalues_z: np.ndarray
    aeroelastic_s: np.ndarray
    min_damping_ratio: float
    flutter_branch_damping_ratio: float
    flutter_branch_frequency_rad_s: float
    gain_margin_low_db: float
    gain_margin_high_db: float
    phase_margin_deg: float
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    eigenvalue_unstable_poles: int = 0
    nyquist_unstable_poles: int | None = None
    open_loop_unstable_poles: int | None = None
    stability_agrees: bool = False
    delay_margin_ms: float = math.nan
    delay_margin_steps: float = math.nan
    sensitivity_peak_db: float = math.nan
    complementary_peak_db: float = math.nan
    control_sensitivity_peak_db: float = math.nan
    sensor_margins: tuple = ()
    eigenvalue_method: str = "dense"
    eigenvalue_circle_radius: float = 0.0
    min_damping_exact: bool = True
    least_found_damping_ratio: float = math.nan
    multiloop_disk_margin: float = math.nan
    multiloop_disk_gain_margin_db: float = math.nan
    multiloop_disk_phase_margin_deg: float = math.nan
    multiloop_disk_margin_upper: float = math.nan
    multiloop_disk_frequency_rad_s: float = math.nan
    input_margins: tuple = ()
    input_multiloop_disk_margin: float = math.nan
    input_multiloop_disk_gain_margin_db: float = math.nan
    input_multiloop_disk_phase_margin_deg: float = math.nan
    input_multiloop_disk_margin_upper: float = math.nan
    input_multiloop_disk_frequency_rad_s: float = math.nan
    #: ``(z, V)``: the closed-loop eigenpairs the eigenvalue part found (the start of a
    #: neighbouring loop's tracking, ``certify(..., spectrum_start=)``); None unless asked
    outer_pairs: tuple | None = None

    @property
    def gain_margin_db(self) -> float:
        """The smaller of the two sides, ``min(GM_high, -GM_low)`` [dB]."""
        return float(min(self.gain_margin_high_db, -self.gain_margin_low_db))

    def to_json(self) -> dict:
        """The certificate's numbers, JSON-compatible (infinities as strings).

        Examples
        --------
        >>> import numpy as np
        >>> from aeroservo.design.plant import torsion_mode_plant
        >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
        >>> from aeroservo.design.certificate import certify
        >>> gain = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
        >>> certify(plant, gain, n_frequencies=300).to_json()["phase_margin_deg"]
        'inf'
        """

        def num(x):
            x = float(x)
            return x if math.isfinite(x) else (None if math.isnan(x) else str(x))

        out = {
            "speed_m_s": self.speed_m_s,
            "stable": self.stable,
            "spectral_radius": self.spectral_radius,
            "min_damping_ratio": num(self.min_damping_ratio),
            "min_damping_exact": bool(self.min_damping_exact),
            "least_found_damping_ratio": num(self.least_found_damping_ratio),
            "flutter_branch_damping_ratio": num(self.flutter_branch_damping_ratio),
            "flutter_branch_frequency_rad_s": num(self.flutter_branch_frequency_rad_s),
            "gain_margin_db": num(self.gain_margin_db),
            "gain_margin_low_db": num(self.gain_margin_low_db),
            "gain_margin_high_db": num(self.gain_margin_high_db),
            "phase_margin_deg": num(self.phase_margin_deg),
            "disk_margin": num(self.disk_margin),
            "disk_gain_margin_db": num(self.disk_gain_margin_db),
            "disk_phase_margin_deg": num(self.disk_phase_margin_deg),
            "eigenvalue_unstable_poles": self.eigenvalue_unstable_poles,
            "nyquist_unstable_poles": self.nyquist_unstable_poles,
            "open_loop_unstable_poles": self.open_loop_unstable_poles,
            "stability_agrees": self.stability_agrees,
            "delay_margin_ms": num(self.delay_margin_ms),
            "delay_margin_steps": num(self.delay_margin_steps),
            "sensitivity_peak_db": num(self.sensitivity_peak_db),
            "complementary_peak_db": num(self.complementary_peak_db),
            "control_sensitivity_peak_db": num(self.control_sensitivity_peak_db),
            "multiloop_disk_margin": num(self.multiloop_disk_margin),
            "multiloop_disk_gain_margin_db": num(self.multiloop_disk_gain_margin_db),
            "multiloop_disk_phase_margin_deg": num(self.multiloop_disk_phase_margin_deg),
            "multiloop_disk_margin_upper": num(self.multiloop_disk_margin_upper),
            "multiloop_disk_frequency_rad_s": num(self.multiloop_disk_frequency_rad_s),
            "sensor_margins": [
                {k: v if isinstance(v, str) else num(v) for k, v in m.items()}
                for m in self.sensor_margins
            ],
            "aeroelastic_modes": [
                {"frequency_rad_s": float(abs(s)), "damping_ratio": float(damping_ratio(s))}
                for s in self.aeroelastic_s
                if abs(s) > 0
            ],
        }
        if self.input_margins:  # several surfaces only: a one-surface record is unchanged
            out["input_margins"] = [
                {k: v if isinstance(v, str) else num(v) for k, v in m.items()}
                for m in self.input_margins
            ]
            for f in dataclasses.fields(self):
                if f.name.startswith("input_multiloop_"):
                    out[f.name] = num(getattr(self, f.name))
        return out


def frequency_grid(dt_s: float, n: int = 1500) -> np.ndarray:
    """Log-spaced grid from 1e-2 rad/s to just below the Nyquist frequency ``pi/dt``.

    Examples
    --------
    >>> from aeroservo.design.certificate import frequency_grid
    >>> omega = frequency_grid(0.005, n=5)
    >>> float(omega[0]), bool(omega[-1] < 3.1416 / 0.005)
    (0.01, True)
    """
    return np.logspace(-2.0, math.log10(math.pi / dt_s * (1 - 1e-9)), n)


def _wrap(x):
    """Angles wrapped to (-pi, pi]."""
    return np.angle(np.exp(1j * np.asarray(x, dtype=float)))


class _Memo:
    """``evaluate`` at single frequencies, each frequency evaluated once: seeded with the
    grid's values (a search's bracket ends are grid points) and keeping every evaluation
    (a root's last iterate is the root returned)."""

    def __init__(self, evaluate, omega=(), values=()):
        self.evaluate = evaluate
        self.known = dict(zip(np.asarray(omega, dtype=float).tolist(), values, strict=True))

    def __call__(self, w: float):
        w = float(w)
        if w not in self.known:
            self.known[w] = complex(self.evaluate(np.array([w]))[0])
        return self.known[w]


def _root(key, evaluate, lo: float, hi: float):
    """``(omega, L)`` of the sign change of ``key(L(omega))`` in ``[lo, hi]``: Brent's method
    on the frequency response to 1e-10 relative in omega; None where the change is a pole
    (``key`` jumps through infinity, not through zero). ``evaluate(omega) -> L`` at one
    frequency (a :class:`_Memo`: the bracket's ends and the root are not evaluated again)."""

    def f(w):
        return float(key(evaluate(w)))

    w = scipy.optimize.brentq(f, lo, hi, xtol=1e-14, rtol=1e-10)
    Lc = complex(evaluate(w))
    scale = max(abs(Lc), 1.0)
    return None if abs(float(key(Lc))) > 1e-6 * scale else (w, Lc)


def _imag(x):
    return np.asarray(x).imag


def _unit(x):
    return np.abs(np.asarray(x)) - 1.0


def _brackets(L, key):
    """Indices ``i`` with a strict sign change of ``key(L)`` on ``[i, i + 1]``; a real end
    (omega = 0, Nyquist) takes its neighbour's sign (it is examined on its own)."""
    k = key(L).astype(float)
    if key is _imag:
        for end, near in ((0, 1), (-1, -2)):
            if abs(k[end]) <= 1e-9 * abs(L[end]):
                k[end] = k[near]
    return np.flatnonzero(np.sign(k[:-1]) * np.sign(k[1:]) < 0)


def loop_crossings(L_jw, omega, evaluate=None, *, negative_axis_only: bool = False):
    """The loop's crossings of the negative real axis and of the unit circle.

    Each sign change of ``Im L`` or ``|L| - 1`` between grid points is refined by Brent's
    method on ``evaluate`` (to 1e-10 relative in omega; a change through a pole is
    dropped), or interpolated on the grid without it; the real ends (omega = 0 and the
    Nyquist frequency, where ``L`` is real) are axis crossings of their own. With
    ``negative_axis_only`` a sign change of ``Im L`` between two points of the right
    half-plane whose ``arg L`` differs by at most :data:`MAX_PHASE_STEP_RAD` is not refined:
    ``L`` crosses the positive real axis there (the negative one is more than pi/4 of phase
    away from both ends), which no margin reads.

    Parameters
    ----------
    L_jw : ndarray, shape (n_omega,), complex
    omega : ndarray, shape (n_omega,)
        Increasing frequencies [rad/s].
    evaluate : callable, optional
        ``evaluate(omega) -> L``.

    Returns
    -------
    axis, unit : list of (float, complex)
        ``(omega [rad/s], L)`` at each crossing of the real axis and of ``|L| = 1``.

    Examples
    --------
    ``L = 0.5 z^-2`` crosses the negative real axis at a quarter of the sampling frequency
    (``L = -0.5``) and is real again, ``+0.5``, at the Nyquist frequency:

    >>> import numpy as np
    >>> from aeroservo.design.certificate import frequency_grid, loop_crossings
    >>> omega = frequency_grid(0.005)
    >>> axis, unit = loop_crossings(0.5 * np.exp(-2j * omega * 0.005), omega,
    ...                             lambda w: 0.5 * np.exp(-2j * np.asarray(w) * 0.005))
    >>> [(round(w, 3), round(L.real, 6)) for w, L in axis], unit
    ([(314.159, -0.5), (628.319, 0.5)], [])
    """
    L = np.asarray(L_jw, dtype=complex)
    om = np.asarray(omega, dtype=float)
    single = None if evaluate is None else _Memo(evaluate, om, L)
    out = []
    for key in (_imag, _unit):
        found = []
        for i in _brackets(L, key):
            if negative_axis_only and key is _imag and _positive_crossing(L[i], L[i + 1]):
                continue
            if evaluate is None:
                ka, kb = key(L[i : i + 2])
                f = ka / (ka - kb)
                found.append((om[i] + f * (om[i + 1] - om[i]), L[i] + f * (L[i + 1] - L[i])))
            else:
                hit = _root(key, single, float(om[i]), float(om[i + 1]))
                if hit is not None:
                    found.append(hit)
        out.append(found)
    for end in (0, -1):  # omega -> 0 and Nyquist: L is real there
        if abs(L[end].imag) <= 1e-6 * abs(L[end]):
            out[0].append((float(om[end]), complex(L[end])))
    return out[0], out[1]


def _positive_crossing(a: complex, b: complex) -> bool:
    """Both ends in the right half-plane, ``arg`` within :data:`MAX_PHASE_STEP_RAD`."""
    return a.real > 0 and b.real > 0 and abs(np.angle(b / a)) <= MAX_PHASE_STEP_RAD


def _phase_margin_deg(Lc: complex) -> float:
    pm = math.degrees(math.atan2(Lc.imag, Lc.real)) + 180.0
    return abs((pm + 180.0) % 360.0 - 180.0)


def _margins(axis, unit) -> tuple[float, float, float, float]:
    """``(gm_low_db, gm_high_db, pm_deg, delay_margin_s)`` from the crossings: the nearest
    critical gains ``-1/L`` below and above 1, the smallest rotation to -1 at a unit-gain
    crossing, and the smallest extra delay ``((arg L + pi) mod 2 pi) / omega`` reaching -1
    there (a delay only lags the phase)."""
    critical = np.array([-1.0 / Lc.real for _, Lc in axis if Lc.real < 0])
    below, above = critical[critical < 1.0], critical[critical > 1.0]
    gm_low = 20 * math.log10(below.max()) if below.size else -math.inf
    gm_high = 20 * math.log10(above.min()) if above.size else math.inf
    pm = min((_phase_margin_deg(Lc) for _, Lc in unit), default=math.inf)
    lags = [(math.atan2(Lc.imag, Lc.real) + math.pi) % (2 * math.pi) / w for w, Lc in unit if w > 0]
    return gm_low, gm_high, float(pm), float(min(lags, default=math.inf))


def loop_margins(L_jw: np.ndarray, omega: np.ndarray, evaluate=None):
    """Two-sided gain margin and phase margin from the loop's frequency response.

    Parameters
    ----------
    L_jw : ndarray, shape (n_omega,), complex
        ``L(e^{j omega dt})`` of the negative-feedback loop ``1 + L``, closed loop stable.
    omega : ndarray, shape (n_omega,)
        Increasing frequencies [rad/s], the last one at (or next to) ``pi/dt``.
    evaluate : callable, optional
        ``evaluate(omega) -> L`` to refine each crossing by root-finding on the frequency
        response (:func:`loop_crossings`); without it crossings are interpolated on the
        grid.

    Returns
    -------
    gm_low_db, gm_high_db, pm_deg : float

    Examples
    --------
    ``L = 0.5 z^-2`` crosses -180 deg at a quarter of the sampling frequency with gain 0.5:
    6.02 dB of gain margin, no lower margin, and no gain crossover (phase margin inf).

    >>> import numpy as np
    >>> from aeroservo.design.certificate import frequency_grid, loop_margins
    >>> omega = frequency_grid(0.005)
    >>> low, high, phase = loop_margins(0.5 * np.exp(-2j * omega * 0.005), omega,
    ...                                 lambda w: 0.5 * np.exp(-2j * np.asarray(w) * 0.005))
    >>> low, round(high, 3), phase
    (-inf, 6.021, inf)
    """
    return _margins(*loop_crossings(L_jw, omega, evaluate))[:3]


def loop_at_actuator(plant, controller) -> ct.StateSpace:
    """``L = -K(z) G_yu(z)``: the loop broken at the actuator input (negative feedback).

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> gain = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
    >>> from aeroservo.design.certificate import loop_at_actuator
    >>> loop_at_actuator(plant, gain).nstates   # the plant's sensor path, a static law
    3
    """
    Ad, Bd, Cd, Dd = (np.asarray(M, dtype=float) for M in controller)
    G = plant.sensor_plant()
    K = ct.ss(Ad, Bd, Cd, Dd, plant.dt_s) if Ad.shape[0] else ct.ss([], [], [], Dd, plant.dt_s)
    return -ct.series(G, K)


def sensor_response(plant) -> SchurResponse | ChainResponse:
    """The command-to-sensors frequency response of ``plant`` (reusable): the shift
    registers eliminated when the state is mostly copies (a UVLM model), else one Schur
    form (:func:`aeroservo.lti.frequency.plant_response`).

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.certificate import sensor_response
    >>> sensor_response(plant)(np.array([1.0, 20.0])).shape   # (n_omega, n_y, n_u)
    (2, 1, 1)
    """
    G = plant.sensor_plant()
    return plant_response(G.A, G.B, G.C, G.D, plant.dt_s)


def loop_response(response: SchurResponse | ChainResponse, controller, omega) -> np.ndarray:
    """``L(e^{j omega dt}) = -K G_yu``, shape (n_omega,), from the plant's response and the
    discrete controller ``(A_d, B_d, C_d, D_d)`` (a 1-output law on the plant's sensors).

    Examples
    --------
    The loop's gain peaks at the torsion mode (20 rad/s):

    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> gain = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
    >>> from aeroservo.design.certificate import loop_response, sensor_response
    >>> L = loop_response(sensor_response(plant), gain, [1.0, 20.0, 100.0])
    >>> int(np.argmax(np.abs(L)))
    1
    """
    G, K, _ = _gains(response, controller, omega)
    return -np.sum(K * G, axis=1)


def _controller_poles(controller) -> np.ndarray:
    Ad = np.atleast_2d(np.asarray(controller[0], dtype=float))
    return np.linalg.eigvals(Ad) if Ad.size else np.zeros(0, complex)


def _gains(response, controller, om, with_phase: bool = False):
    """``(G (n_omega, n_y), K (n_omega, n_y), arg det S_plant (n_omega,) or None)``."""
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, dtype=float)) for M in controller)
    om = np.atleast_1d(np.asarray(om, dtype=float))
    G, phase = response.evaluate(om, with_phase)
    G = G[:, :, 0]
    K = np.broadcast_to(Dd.reshape(1, -1).astype(complex), G.shape).copy()
    n_c = Ad.shape[0] if Ad.size else 0
    if n_c:
        z = np.exp(1j * om * response.dt_s)
        eye = np.eye(n_c)
        Cd1, Bd2 = Cd.reshape(1, n_c), Bd.reshape(n_c, -1)
        for i, zi in enumerate(z):
            K[i] += (Cd1 @ np.linalg.solve(zi * eye - Ad, Bd2)).reshape(-1)
    return G, K, phase


@dataclasses.dataclass(frozen=True, eq=False)
class LoopAnalysis:
    """The frequency-domain numbers of one loop (see :func:`analyse_loop`).

    Attributes
    ----------
    omega_rad_s : ndarray, shape (n,)
        The refined grid, 0 to the Nyquist frequency ``pi/dt`` [rad/s].
    L : ndarray, shape (n,), complex
        Loop broken at the actuator, ``L = -K G`` (negative-feedback convention).
    sensor_loops : ndarray, shape (n, n_y), complex
        Loop broken at each sensor with the others closed,
        ``L_j = -K_j G_j / (1 + L + K_j G_j)``.
    open_loop_unstable_poles : int or None
        Poles of the plant and the controller outside the unit circle (argument principle on
        the plant's ``det S(z)``; the controller's eigenvalues); None: not resolved.
    nyquist_unstable_poles : int or None
        Closed-loop poles outside the unit circle by the Nyquist criterion,
        ``P - W(1 + L)`` (W: counter-clockwise winding of ``1 + L`` about 0 on the circle).
    gain_margin_low_db, gain_margin_high_db, phase_margin_deg : float
    delay_margin_s : float
        Smallest extra loop delay that reaches -1 at a gain crossover,
        ``((arg L + pi) mod 2 pi) / omega_c`` [s] (inf: no crossover).
    disk_margin, disk_gain_margin_db, disk_phase_margin_deg : float
        Balanced disk margin, refined at its minimum (Brent search between the neighbouring
        grid points).
    sensitivity_peak_db, complementary_peak_db, control_sensitivity_peak_db : float
        Peaks of ``|S| = |1/(1+L)|``, ``|T| = |L/(1+L)|`` and ``||K S||_2`` (sensors to
        command, rad per sensor unit) [dB].
    multiloop : MultiloopDiskMargin or None
        The multiloop disk margin at the sensors (``L_o = -G K``, every sensor broken at once).
    input_multiloop : MultiloopDiskMargin or None
        Several inputs (:func:`analyse_surfaces`): the multiloop disk margin at the inputs.
    input_margins, sensor_margins : tuple of dict
        Several inputs: the loop-at-a-time margins per input and per sensor
        (:func:`sensor_loop_margins`' keys); empty for one input.
    """

    omega_rad_s: np.ndarray
    L: np.ndarray
    sensor_loops: np.ndarray
    open_loop_unstable_poles: int | None
    nyquist_unstable_poles: int | None
    gain_margin_low_db: float
    gain_margin_high_db: float
    phase_margin_deg: float
    delay_margin_s: float
    disk_margin: float
    disk_gain_margin_db: float
    disk_phase_margin_deg: float
    sensitivity_peak_db: float
    complementary_peak_db: float
    control_sensitivity_peak_db: float
    multiloop: MultiloopDiskMargin | None = None
    input_multiloop: MultiloopDiskMargin | None = None
    input_margins: tuple = ()
    sensor_margins: tuple = ()


#: Largest change of a tracked phase (the plant's and the controller's characteristic
#: phases, ``arg L``, ``arg(1 + L)``) between neighbouring grid points before the
#: interval is halved [rad]: well below pi, so the winding numbers are counted exactly and
#: a lightly damped pole's resonance (a phase change of about pi over ``1 - |z|``) is never
#: stepped over.
MAX_PHASE_STEP_RAD = math.pi / 4
#: Points of the certificate's base grid (log-spaced, 1e-2 rad/s to Nyquist; 2.3 % apart):
#: a detection aid only, since every interval is halved until the tracked phases move less
#: than :data:`MAX_PHASE_STEP_RAD` and every crossing and extremum is then refined on the
#: response (on the four demo plants 500 and 1500 points give margins equal to 1e-10 and
#: the same pole counts; 1500 was the nested-grid certificate's).
BASE_GRID_POINTS = 500
#: Halvings of an interval at most (an interval of 2^-40 of the grid's spacing is a pole on
#: the unit circle, where the counts are not resolved).
MAX_REFINEMENTS = 40


def _track(response, controller, poles_K, om):
    """Grid values: ``G, K, L`` and the three tracked phases at ``om``."""
    G, K, phase = _gains(response, controller, om, with_phase=True)
    L = -np.sum(K * G, axis=1)
    z = np.exp(1j * om * response.dt_s)
    phase_K = np.sum(np.angle(1.0 - poles_K[None, :] / z[:, None]), axis=1)
    return {"om": om, "G": G, "K": K, "L": L, "phase": phase, "phase_K": phase_K}


def _merge(a, b):
    order = np.argsort(np.concatenate([a["om"], b["om"]]), kind="stable")
    return {k: np.concatenate([a[k], b[k]])[order] for k in a}


def _refined(response, controller, poles_K, omega):
    """The grid with every interval halved until each tracked phase moves less than
    :data:`MAX_PHASE_STEP_RAD` across it; ``resolved`` False when a pole on the unit circle
    stopped the halving."""
    data = _track(response, controller, poles_K, omega)
    for _ in range(MAX_REFINEMENTS):
        om = data["om"]
        steps = [np.abs(_wrap(np.diff(data[k]))) for k in ("phase", "phase_K")]
        for f in (data["L"], 1.0 + data["L"]):  # no real-axis crossing pair is stepped over
            steps.append(np.abs(_wrap(np.diff(np.angle(f)))))
        wide = np.diff(om) > 1e-12 * np.maximum(om[1:], 1.0)
        bad = (np.maximum.reduce(steps) > MAX_PHASE_STEP_RAD) & wide
        if not bad.any():
            return data, True
        mids = 0.5 * (om[:-1] + om[1:])[bad]
        data = _merge(data, _track(response, controller, poles_K, mids))
    return data, False


def _count(turns: float):
    """An integer count from a sum of half-turns, None when it is not near an integer."""
    k = round(turns)
    return int(k) if abs(turns - k) < 0.05 else None


def _disk_alpha(L):
    with np.errstate(divide="ignore", invalid="ignore"):
        return 1.0 / np.abs(1.0 / (1.0 + np.asarray(L)) - 0.5)


#: Tolerance of the extrema's searches in omega, relative to ``|omega| + 1e-2 rad/s`` (the
#: base grid's lowest frequency, so a search at a flat end near omega = 0 stops instead of
#: halving towards 0): ``sqrt(eps)``, as scipy's bounded Brent that the certificate used
#: before. A value at a minimum moves with the square of the error in omega: ~1e-12
#: relative for a resonance of 1 % damping.
EXTREMUM_XTOL = 1.4901161193847656e-08
#: The frequency added to ``|omega|`` in :data:`EXTREMUM_XTOL` [rad/s].
_XTOL_FLOOR_RAD_S = 1e-2
_GOLDEN = 0.3819660112501051


def _parabolic_step(x, w, v, fx, fw, fv):
    """``(p, q)``: the step ``p / q`` from ``x`` to the vertex of the parabola through the
    three points (``q >= 0``)."""
    r = (x - w) * (fx - fv)
    q = (x - v) * (fx - fw)
    p = (x - v) * q - (x - w) * r
    q = 2.0 * (q - r)
    return (-p, q) if q > 0.0 else (p, -q)


def _minimum(f, a: float, x: float, b: float, fa: float, fx: float, fb: float) -> float:
    """The minimum of ``f`` in the bracket ``a < x < b`` (``f(x) <= f(a), f(b)``, values
    given): Brent's method (parabolic steps through the best three points, golden-section
    steps when a parabola is not trusted) to :data:`EXTREMUM_XTOL` in omega. The
    three known points seed the first parabola, so no evaluation is spent re-finding what
    the grid already gave."""
    w, fw, v, fv = (a, fa, b, fb) if fa <= fb else (b, fb, a, fa)
    d = e = b - a  # the last two steps: a first parabolic step is trusted
    for _ in range(200):
        xm, tol1 = 0.5 * (a + b), EXTREMUM_XTOL * (abs(x) + _XTOL_FLOOR_RAD_S)
        if abs(x - xm) <= 2.0 * tol1 - 0.5 * (b - a):
            break
        p, q = _parabolic_step(x, w, v, fx, fw, fv)
        if abs(e) > tol1 and abs(p) < abs(0.5 * q * e) and q * (a - x) < p < q * (b - x):
            e, d = d, p / q
            if (x + d) - a < 2.0 * tol1 or b - (x + d) < 2.0 * tol1:
                d = math.copysign(tol1, xm - x)
        else:
            e = (a - x) if x >= xm else (b - x)
            d = _GOLDEN * e
        u = x + (d if abs(d) >= tol1 else math.copysign(tol1, d))
        fu = float(f(u))
        if fu <= fx:
            a, b = (x, b) if u >= x else (a, x)
            v, fv, w, fw, x, fx = w, fw, x, fx, u, fu
        else:
            a, b = (u, b) if u < x else (a, u)
            if fu <= fw or w == x:
                v, fv, w, fw = w, fw, u, fu
            elif fu <= fv or v in (x, w):
                v, fv = u, fu
    return fx


def _refine_extremum(f, om, values, *, n_best: int = 3):
    """The smallest value of ``f`` near the ``n_best`` smallest local minima of ``values``
    on the grid ``om`` (Brent between the neighbouring grid points, :func:`_minimum`)."""
    v = np.asarray(values, dtype=float)
    inner = np.flatnonzero((v[1:-1] <= v[:-2]) & (v[1:-1] <= v[2:])) + 1
    best = float(np.min(v))
    for i in inner[np.argsort(v[inner])][:n_best]:
        lo, mid, hi = (float(om[k]) for k in (i - 1, i, i + 1))
        best = min(best, _minimum(f, lo, mid, hi, v[i - 1], v[i], v[i + 1]))
    return best


def _disk_numbers(alpha: float):
    return (alpha, *disk_numbers(alpha))


def _db(x: float) -> float:
    return 20 * math.log10(x) if x > 0 else -math.inf


def analyse_loop(response, controller, *, n_frequencies: int = BASE_GRID_POINTS) -> LoopAnalysis:
    """Exact margins, stability count and peaks of the loop broken at the actuator.

    The grid is :func:`frequency_grid` with omega = 0 and the Nyquist frequency added, each
    interval halved while a tracked phase moves more than :data:`MAX_PHASE_STEP_RAD`
    across it (so no resonance of a lightly damped pole is stepped over); crossings are
    refined by root-finding (:func:`loop_crossings`), the disk margin and the peaks by a
    bounded search at their grid extrema. Stability is counted by the discrete Nyquist
    criterion against the open-loop poles outside the unit circle (their number from the
    argument principle on the plant's characteristic phase).

    Parameters
    ----------
    response : SchurResponse or ChainResponse
        The plant's command-to-sensors response (:func:`sensor_response`).
    controller : tuple
        Discrete ``(A_d, B_d, C_d, D_d)`` on the plant's sensors (positive feedback,
        ``u = K y``).
    n_frequencies : int
        Points of the base grid.

    Returns
    -------
    LoopAnalysis

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> from aeroservo.design.certificate import analyse_loop, sensor_response
    >>> gain = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
    >>> loop = analyse_loop(sensor_response(plant), gain, n_frequencies=300)
    >>> loop.open_loop_unstable_poles, loop.nyquist_unstable_poles
    (0, 0)
    """
    dt = response.dt_s
    poles_K = _controller_poles(controller)
    ends = [
        w
        for w, z in ((0.0, 1.0), (math.pi / dt, -1.0))
        if not np.any(np.abs(poles_K - z) < 1e-12)  # a controller pole at z = +-1 (integrator)
    ]
    omega = np.sort(np.concatenate([ends, frequency_grid(dt, n_frequencies)]))
    data, resolved = _refined(response, controller, poles_K, omega)
    om, L = data["om"], data["L"]
    half_turns = [np.sum(_wrap(np.diff(data[k]))) / math.pi for k in ("phase", "phase_K")]
    rd = np.sum(_wrap(np.diff(np.angle(1.0 + L)))) / math.pi
    p_plant = _count(-half_turns[0])
    p_ctrl = int(np.sum(np.abs(poles_K) > 1.0))
    P = None if (p_plant is None or not resolved) else p_plant + p_ctrl
    w = _count(rd)
    Z = None if (P is None or w is None) else P - w

    def evaluate(x):
        return loop_response(response, controller, x)

    gm_low, gm_high, pm, delay = _margins(*loop_crossings(L, om, evaluate, negative_axis_only=True))
    alpha = _refine_extremum(lambda x: _disk_alpha(evaluate(np.array([x])))[0], om, _disk_alpha(L))
    peaks = _peaks(data, om, response, controller)
    multiloop = multiloop_disk_margin(
        *_sensor_loop_matrix(data["G"], data["K"], om, response, controller)
    )
    KG = data["K"] * data["G"]
    sensor_loops = -KG / (1.0 + L[:, None] + KG)
    return LoopAnalysis(
        omega_rad_s=om,
        L=L,
        sensor_loops=sensor_loops,
        open_loop_unstable_poles=P,
        nyquist_unstable_poles=Z,
        gain_margin_low_db=gm_low,
        gain_margin_high_db=gm_high,
        phase_margin_deg=pm,
        delay_margin_s=delay,
        disk_margin=_disk_numbers(alpha)[0],
        disk_gain_margin_db=_disk_numbers(alpha)[1],
        disk_phase_margin_deg=_disk_numbers(alpha)[2],
        **peaks,
        multiloop=multiloop,
    )


def _sensor_loop_matrix(G, K, om, response, controller):
    """``(L_o, omega, evaluate)``: the loop broken at every sensor at once, ``L_o = -G K``
    (n_omega, n_y, n_y), on the grid and at single frequencies."""

    def outer(G, K):
        return -G[:, :, None] * K[:, None, :]

    def evaluate(x):
        return outer(*_gains(response, controller, x)[:2])

    return outer(G, K), om, evaluate


def _peaks(data, om, response, controller) -> dict:
    """Peaks of |S|, |T|, ||KS|| [dB], each refined at its three largest grid maxima."""
    funcs = {
        "sensitivity_peak_db": lambda L, K: np.abs(1.0 / (1.0 + L)),
        "complementary_peak_db": lambda L, K: np.abs(L / (1.0 + L)),
        "control_sensitivity_peak_db": lambda L, K: np.linalg.norm(K, axis=1) / np.abs(1.0 + L),
    }
    out = {}
    for name, g in funcs.items():

        def neg(w, g=g):
            G, K, _ = _gains(response, controller, np.array([w]))
            return -g(-np.sum(K * G, axis=1), K)[0]

        out[name] = _db(-_refine_extremum(neg, om, -g(data["L"], data["K"])))
    return out


def sensor_loop_margins(analysis: LoopAnalysis, response, controller) -> list[dict]:
    """Loop-at-a-time margins at each sensor (the others closed), refined like the
    actuator's.

    Parameters
    ----------
    analysis : LoopAnalysis
    response, controller
        As for :func:`analyse_loop`.

    Returns
    -------
    list of dict
        Per sensor: ``gain_margin_low_db``, ``gain_margin_high_db``, ``phase_margin_deg``,
        ``disk_margin``, ``delay_margin_s``.

    Examples
    --------
    One sensor: its loop is the actuator's.

    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> from aeroservo.design.certificate import (analyse_loop, sensor_loop_margins,
    ...                                           sensor_response)
    >>> plant = torsion_mode_plant()
    >>> gain = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
    >>> r = sensor_response(plant)
    >>> loop = analyse_loop(r, gain, n_frequencies=300)
    >>> m = sensor_loop_margins(loop, r, gain)[0]
    >>> bool(abs(m["gain_margin_high_db"] - loop.gain_margin_high_db) < 1e-9)
    True
    """
    om = analysis.omega_rad_s
    out = []
    for j in range(analysis.sensor_loops.shape[1]):

        def evaluate(x, j=j):
            G, K, _ = _gains(response, controller, x)
            L = -np.sum(K * G, axis=1)
            KG = K[:, j] * G[:, j]
            return -KG / (1.0 + L + KG)

        Lj = analysis.sensor_loops[:, j]
        low, high, pm, delay = _margins(*loop_crossings(Lj, om, evaluate, negative_axis_only=True))
        alpha = _refine_extremum(
            lambda x, e=evaluate: _disk_alpha(e(np.array([x])))[0], om, _disk_alpha(Lj)
        )
        out.append(
            {
                "gain_margin_low_db": low,
                "gain_margin_high_db": high,
                "phase_margin_deg": pm,
                "disk_margin": float(alpha),
                "delay_margin_s": delay,
            }
        )
    return out


def _surface_gains(response, controller, om, with_phase: bool = False):
    """``(G (n_omega, n_y, n_u), K (n_omega, n_u, n_y), arg det S_plant or None)``: the
    plant's and the controller's frequency responses of a law on several inputs."""
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, dtype=float)) for M in controller)
    om = np.atleast_1d(np.asarray(om, dtype=float))
    G, phase = response.evaluate(om, with_phase)
    K = np.broadcast_to(Dd.astype(complex), (om.size, *Dd.shape)).copy()
    n_c = Ad.shape[0] if Ad.size else 0
    if n_c:
        z = np.exp(1j * om * response.dt_s)
        for i, zi in enumerate(z):
            K[i] += Cd.reshape(-1, n_c) @ np.linalg.solve(zi * np.eye(n_c) - Ad, Bd)
    return G, K, phase


def _loops_at(T):
    """Loop-at-a-time loops ``L_i = 1 / [(I - T)^{-1}]_ii - 1`` (n_omega, p) of the positive
    return ratio ``T`` (n_omega, p, p): the loop broken at channel ``i``, the others closed
    (negative-feedback convention; ``-T`` for one channel)."""
    S = np.linalg.inv(np.eye(T.shape[-1])[None] - T)
    return 1.0 / np.diagonal(S, axis1=1, axis2=2) - 1.0


def input_loops(response, controller, omega) -> np.ndarray:
    """Loop-at-a-time loops at each input of a law on several surfaces, shape
    (n_omega, n_u): ``L_i = 1/[(I - K G)^{-1}]_ii - 1``, the loop broken at input ``i`` with
    the others closed (negative-feedback convention; for one input ``L = -K G``, the
    one-surface :func:`loop_response`).

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.certificate import input_loops, loop_response, sensor_response
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> r = sensor_response(torsion_mode_plant())
    >>> gain = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
    >>> w = [1.0, 20.0]
    >>> bool(np.allclose(input_loops(r, gain, w)[:, 0], loop_response(r, gain, w)))
    True
    """
    G, K, _ = _surface_gains(response, controller, omega)
    return _loops_at(K @ G)


def _surface_track(response, controller, poles_K, om):
    """Grid values of a law on several inputs: ``G, K``, the loops broken at each input and
    at each sensor, ``L = det(I - K G) - 1`` (the return difference's determinant, whose
    winding counts the closed loop's unstable poles) and the tracked phases."""
    G, K, phase = _surface_gains(response, controller, om, with_phase=True)
    T = K @ G
    z = np.exp(1j * om * response.dt_s)
    return {
        "om": om,
        "G": G,
        "K": K,
        "L": np.linalg.det(np.eye(T.shape[-1])[None] - T) - 1.0,
        "inputs": _loops_at(T),
        "sensors": _loops_at(G @ K),
        "phase": phase,
        "phase_K": np.sum(np.angle(1.0 - poles_K[None, :] / z[:, None]), axis=1),
    }


def _surface_refined(response, controller, poles_K, omega):
    """:func:`_refined` for a law on several inputs: each interval halved until the
    tracked phases, ``arg det(I - K G)`` and every loop-at-a-time loop (and ``1 +`` it)
    move less than :data:`MAX_PHASE_STEP_RAD` across it."""
    data = _surface_track(response, controller, poles_K, omega)
    for _ in range(MAX_REFINEMENTS):
        om = data["om"]
        loops = [1.0 + data["L"], *np.hstack([data["inputs"], data["sensors"]]).T]
        loops += [1.0 + x for x in loops[1:]]
        steps = [np.abs(_wrap(np.diff(data[k]))) for k in ("phase", "phase_K")]
        steps += [np.abs(_wrap(np.diff(np.angle(f)))) for f in loops]
        wide = np.diff(om) > 1e-12 * np.maximum(om[1:], 1.0)
        bad = (np.maximum.reduce(steps) > MAX_PHASE_STEP_RAD) & wide
        if not bad.any():
            return data, True
        mids = 0.5 * (om[:-1] + om[1:])[bad]
        new = _surface_track(response, controller, poles_K, mids)
        order = np.argsort(np.concatenate([om, mids]), kind="stable")
        data = {k: np.concatenate([data[k], new[k]])[order] for k in data}
    return data, False


def _channel_margins(loop, om, evaluate) -> dict:
    """Margins of one loop-at-a-time loop on the grid, refined on ``evaluate``."""
    low, high, pm, delay = _margins(*loop_crossings(loop, om, evaluate))
    alpha = _refine_extremum(
        lambda x: _disk_alpha(evaluate(np.array([x])))[0], om, _disk_alpha(loop)
    )
    return {
        "gain_margin_low_db": low,
        "gain_margin_high_db": high,
        "phase_margin_deg": pm,
        "disk_margin": float(alpha),
        "delay_margin_s": delay,
    }


def _surface_peaks(data, om, response, controller) -> dict:
    """Peaks of ``sigma_max`` of ``S_u = (I - K G)^{-1}``, ``T_u = I - S_u`` and ``S_u K``
    (sensor noise to commands) [dB], each refined at its three largest grid maxima."""

    def values(G, K):
        S = np.linalg.inv(np.eye(K.shape[1])[None] - K @ G)
        sv = [np.linalg.norm(M, ord=2, axis=(1, 2)) for M in (S, np.eye(K.shape[1]) - S, S @ K)]
        return dict(zip(("sensitivity", "complementary", "control_sensitivity"), sv, strict=True))

    grid = values(data["G"], data["K"])
    out = {}
    for name, v in grid.items():

        def neg(w, name=name):
            G, K, _ = _surface_gains(response, controller, np.array([w]))
            return -values(G, K)[name][0]

        out[f"{name}_peak_db"] = _db(-_refine_extremum(neg, om, -v))
    return out


def _worst(margins) -> dict:
    """The loop-at-a-time margins' worst values over the channels (each side apart)."""
    return {
        "gain_margin_low_db": max(m["gain_margin_low_db"] for m in margins),
        "gain_margin_high_db": min(m["gain_margin_high_db"] for m in margins),
        "phase_margin_deg": min(m["phase_margin_deg"] for m in margins),
        "delay_margin_s": min(m["delay_margin_s"] for m in margins),
        "disk_margin": min(m["disk_margin"] for m in margins),
    }


def analyse_surfaces(response, controller, *, n_frequencies: int = BASE_GRID_POINTS):
    """:func:`analyse_loop` for a law on several inputs (one command per surface).

    The stability count is the multivariable Nyquist criterion on ``det(I - K G)`` (the
    return difference at the inputs; ``P - W``, the open-loop poles as for one input); the
    loop is broken at each input with the others closed (loop-at-a-time,
    ``L_i = 1/[(I - K G)^{-1}]_ii - 1``) and at each sensor likewise, every one refined like
    the one-input loop; the multiloop disk margins at the sensors and at the inputs
    (:func:`aeroservo.lti.multiloop.input_disk_margin`). The analysis' own gain, phase,
    delay and disk margins are the worst over the inputs' loops.

    Parameters
    ----------
    response : SchurResponse or ChainResponse
        The plant's commands-to-sensors response (``n_u`` inputs).
    controller : tuple
        Discrete ``(A_d, B_d, C_d, D_d)``, ``D_d`` of shape ``(n_u, n_y)``.
    n_frequencies : int

    Returns
    -------
    LoopAnalysis
        ``L`` is ``det(I - K G) - 1``; ``input_margins`` and ``sensor_margins`` per channel.

    Examples
    --------
    Two copies of the toy wing, each read by its own twist rate and driven by its own
    surface: each input's margins are the one-surface loop's.

    >>> import numpy as np, control as ct
    >>> from aeroservo.design.certificate import analyse_loop, analyse_surfaces
    >>> from aeroservo.lti.frequency import plant_response
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> one = torsion_mode_plant().sensor_plant()
    >>> two = ct.append(one, one)
    >>> K2 = (np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.diag([0.05, 0.05]))
    >>> K1 = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
    >>> a2 = analyse_surfaces(plant_response(two.A, two.B, two.C, two.D, 0.005), K2)
    >>> a1 = analyse_loop(plant_response(one.A, one.B, one.C, one.D, 0.005), K1)
    >>> bool(abs(a2.input_margins[1]["gain_margin_high_db"] - a1.gain_margin_high_db) < 1e-8)
    True
    """
    dt = response.dt_s
    poles_K = _controller_poles(controller)
    ends = [
        w for w, z in ((0.0, 1.0), (math.pi / dt, -1.0)) if not np.any(np.abs(poles_K - z) < 1e-12)
    ]
    omega = np.sort(np.concatenate([ends, frequency_grid(dt, n_frequencies)]))
    data, resolved = _surface_refined(response, controller, poles_K, omega)
    om = data["om"]
    p_plant = _count(-np.sum(_wrap(np.diff(data["phase"]))) / math.pi)
    P = None if (p_plant is None or not resolved) else p_plant + int(np.sum(np.abs(poles_K) > 1))
    w = _count(np.sum(_wrap(np.diff(np.angle(1.0 + data["L"])))) / math.pi)
    channels = {}
    for key in ("inputs", "sensors"):

        def evaluate(x, j, key=key):
            G, K, _ = _surface_gains(response, controller, x)
            return _loops_at(K @ G if key == "inputs" else G @ K)[:, j]

        channels[key] = [
            _channel_margins(data[key][:, j], om, functools.partial(evaluate, j=j))
            for j in range(data[key].shape[1])
        ]
    worst = _worst(channels["inputs"])

    def outer(x):
        G, K, _ = _surface_gains(response, controller, x)
        return -G @ K

    def gains(x):
        return _surface_gains(response, controller, x)[:2]

    return LoopAnalysis(
        omega_rad_s=om,
        L=data["L"],
        sensor_loops=data["sensors"],
        open_loop_unstable_poles=P,
        nyquist_unstable_poles=None if (P is None or w is None) else P - w,
        gain_margin_low_db=worst["gain_margin_low_db"],
        gain_margin_high_db=worst["gain_margin_high_db"],
        phase_margin_deg=worst["phase_margin_deg"],
        delay_margin_s=worst["delay_margin_s"],
        disk_margin=worst["disk_margin"],
        disk_gain_margin_db=disk_numbers(worst["disk_margin"])[0],
        disk_phase_margin_deg=disk_numbers(worst["disk_margin"])[1],
        **_surface_peaks(data, om, response, controller),
        multiloop=multiloop_disk_margin(-data["G"] @ data["K"], om, outer),
        input_multiloop=input_disk_margin(data["G"], data["K"], om, gains),
        input_margins=tuple(channels["inputs"]),
        sensor_margins=tuple(channels["sensors"]),
    )


def certify(
    plant,
    controller,
    *,
    select_modes=None,
    flutter_reference=None,
    n_frequencies: int = BASE_GRID_POINTS,
    closed_loop_A=None,
    response: SchurResponse | ChainResponse | None = None,
    spectrum_start=None,
) -> Certificate:
    """Exact eigenvalues, damping, margins, stability count and peaks of one closed loop
    (see the module notes; the frequency-domain part is :func:`analyse_loop`).

    Parameters
    ----------
    plant : DesignPlant
        Full-order design plant.
    controller : tuple
        Discrete ``(A_d, B_d, C_d, D_d)`` at this plant's step.
    select_modes : callable, optional
        ``select_modes(eigenvalues_z (n,), wing_vectors (n_wing, n)) -> bool mask``: the
        aeroelastic modes. Default: every eigenvalue with ``|s| <= 0.2 pi / dt`` in the
        upper half-plane (a generic stand-in for plants without labelled states).
    flutter_reference : (ndarray of int, ndarray complex), optional
        Indices of the structural states in the wing state vector and the open-loop
        flutter mode's eigenvector on them.
    n_frequencies : int
        Points of the frequency grid.
    closed_loop_A : ndarray, optional
        The closed loop's state matrix from :func:`aeroservo.controllers.close_loop` (the
        loop exactly as the march applies the controller; wing states first). Default:
        :func:`closed_loop_matrices` of ``plant`` (the synthesis's formula; the two are
        tested equal).
    response : SchurResponse or ChainResponse, optional
        :func:`sensor_response` of ``plant`` when the caller already has it (it does not
        depend on the controller: one per plant serves every law certified on it).
    spectrum_start : ndarray, shape (n_closed_loop_states, k), optional
        Eigenvectors of a neighbouring closed loop (its certificate's ``outer_pairs[1]``,
        e.g. the next speed's): the outer eigenvalues are continued from them (Rayleigh-Ritz
        and Newton on the copies-eliminated characteristic matrix) and kept only when the
        argument principle counts exactly those outside the circle, else found by Arnoldi as
        without it (``eigenvalue_method`` says which); the certificate then keeps its own
        ``outer_pairs`` for the next loop. An array with no columns: Arnoldi, the pairs kept.

    Returns
    -------
    Certificate

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.design.plant import torsion_mode_plant
    >>> plant = torsion_mode_plant()  # one 20 rad/s torsion mode, twist-rate sensor
    >>> gain = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.array([[0.05]]))
    >>> from aeroservo.design.certificate import certify
    >>> cert = certify(plant, gain, n_frequencies=300)
    >>> bool(cert.spectral_radius < 1.0), round(cert.gain_margin_db, 1)
    (True, 68.5)
    """
    dt = plant.dt_s
    if closed_loop_A is None:
        A_cl = closed_loop_matrices(plant.matrices(), *controller)[0]
    else:
        A_cl = np.asarray(closed_loop_A, dtype=float)
    eig = _closed_loop_modes(
        A_cl, dt, plant.n_wing_states, select_modes, flutter_reference, spectrum_start
    )
    if response is None:
        response = sensor_response(plant)
    surfaces = getattr(plant, "controls", ())
    if len(surfaces) > 1:
        loop = analyse_surfaces(response, controller, n_frequencies=n_frequencies)
        sensor_margins = [dict(m) for m in loop.sensor_margins]
    else:
        loop = analyse_loop(response, controller, n_frequencies=n_frequencies)
        sensor_margins = sensor_loop_margins(loop, response, controller)
    n_out = int(np.sum(np.abs(eig["eigenvalues_z"]) >= 1.0))
    agrees = loop.nyquist_unstable_poles is not None and loop.nyquist_unstable_poles == n_out
    return Certificate(
        speed_m_s=plant.speed_m_s,
        dt_s=dt,
        stable=bool(eig["spectral_radius"] < 1.0 and agrees),
        **eig,
        gain_margin_low_db=loop.gain_margin_low_db,
        gain_margin_high_db=loop.gain_margin_high_db,
        phase_margin_deg=loop.phase_margin_deg,
        disk_margin=loop.disk_margin,
        disk_gain_margin_db=loop.disk_gain_margin_db,
        disk_phase_margin_deg=loop.disk_phase_margin_deg,
        eigenvalue_unstable_poles=n_out,
        nyquist_unstable_poles=loop.nyquist_unstable_poles,
        open_loop_unstable_poles=loop.open_loop_unstable_poles,
        stability_agrees=agrees,
        delay_margin_ms=1e3 * loop.delay_margin_s,
        delay_margin_steps=loop.delay_margin_s / dt,
        sensitivity_peak_db=loop.sensitivity_peak_db,
        complementary_peak_db=loop.complementary_peak_db,
        control_sensitivity_peak_db=loop.control_sensitivity_peak_db,
        sensor_margins=tuple(
            dict(m, sensor=name, delay_margin_ms=1e3 * m.pop("delay_margin_s"))
            for name, m in zip(plant.sensors, sensor_margins, strict=True)
        ),
        **_multiloop_fields(loop.multiloop),
        **_input_fields(loop, surfaces),
    )


def _input_fields(loop: LoopAnalysis, surfaces) -> dict:
    """A law on several surfaces: its per-input margins and the multiloop margin at the
    inputs (the certificate's fields); nothing for one surface."""
    if not loop.input_margins:
        return {}
    names = [str(c)[: -len("_command_rad")] for c in surfaces]
    fields = {f"input_{k}": v for k, v in _multiloop_fields(loop.input_multiloop).items()}
    fields["input_margins"] = tuple(
        {
            "surface": name,
            **{k: v for k, v in m.items() if k != "delay_margin_s"},
            "delay_margin_ms": 1e3 * m["delay_margin_s"],
        }
        for name, m in zip(names, loop.input_margins, strict=True)
    )
    return fields


def _multiloop_fields(m: MultiloopDiskMargin | None) -> dict:
    if m is None:
        return {}
    return {
        "multiloop_disk_margin": m.disk_margin,
        "multiloop_disk_gain_margin_db": m.gain_margin_db,
        "multiloop_disk_phase_margin_deg": m.phase_margin_deg,
        "multiloop_disk_margin_upper": m.disk_margin_upper,
        "multiloop_disk_frequency_rad_s": m.frequency_rad_s,
    }


#: Closed loops of at least this many states, most of them shift registers
#: (:func:`aeroservo.lti.frequency.copy_chains`), get their outer eigenvalues by Arnoldi
#: instead of a dense eigen-decomposition (:func:`_outer_spectrum`).
ARNOLDI_MIN_STATES = 300
#: Eigenvalues asked of Arnoldi (the largest in modulus); the circle that separates them
#: is placed in the widest relative gap of their moduli past the first half.
ARNOLDI_EIGENVALUES = 40
#: Arnoldi basis sizes over the eigenvalues asked, tried in turn. The wake's own
#: eigenvalues crowd a ring just inside the structural modes (Goland at 268.9 m/s, 0.67 ms:
#: 145 of 2737 outside |z| = 0.9, consecutive moduli 1e-4 apart), so a basis of 3 k stalls
#: there (no convergence in 50 restarts; ARPACK's default of 10 n restarts ran for more
#: than 16 min on the 5718-state loop); 6 k converged in 5 s. 3 k first: where it
#: converges (luton1991's loops) the pairs are those of before.
ARNOLDI_BASIS_FACTORS = (3, 6)
#: Loops of at least this many states never take the dense path when the circle is found
#: (a dense eigen-decomposition of Goland's 5718-state loop: 296 s for the eigenvalues
#: alone at load 6); their least damping may then be a certified lower bound
#: (:attr:`Certificate.min_damping_exact`).
DENSE_MAX_STATES = 2500
#: Their Arnoldi: the leading pairs converged within this many restarts, to this relative
#: residual (then Newton polishes each to rounding). Goland at 124.2 m/s: 18 of 40 (every
#: eigenvalue outside |z| = 0.98) in 9 s.
LARGE_ARNOLDI_RESTARTS = 30
LARGE_ARNOLDI_TOL = 1e-10
#: The circle of a leading set lies this fraction inside its smallest modulus (and a gap
#: between consecutive moduli must be at least this wide to hold a circle).
LEADING_GAP = 1e-3
#: Circles tried at most on a leading set (each one argument-principle count).
LEADING_CANDIDATES = 3
#: Implicit restarts at most per basis size: a loop that converges with neither takes the
#: dense path.
ARNOLDI_MAX_RESTARTS = 100
#: Points of the uniform grid (0 to Nyquist) on which the count starts; each interval is
#: then halved while the phase moves more than :data:`MAX_PHASE_STEP_RAD` across it.
COUNT_GRID_POINTS = 65


#: Phase evaluations at most of a count that checks continued eigenvalues (a circle placed
#: next to an eigenvalue the continuation missed makes the phase steep: Arnoldi is cheaper).
MAX_TRACKED_COUNT_POINTS = 600


def _outside_count(A, dt, radius, near, max_points=None):
    """Eigenvalues of ``A`` outside ``|z| = radius`` by the argument principle, None when the
    phase is not resolved: ``A / radius`` scaled by ``diag(radius^depth)`` (a similarity:
    the copy rows stay exact copies) is the matrix whose characteristic phase
    (:meth:`ChainResponse.characteristic_phase`, copies eliminated) falls by ``pi`` per
    eigenvalue outside the unit circle from omega = 0 to Nyquist. The grid is uniform, with
    points added around the angle of each eigenvalue ``near`` the circle (spaced by a
    fraction of its distance, so a pair straddling the circle is not stepped over), then
    halved while the phase moves more than :data:`MAX_PHASE_STEP_RAD`."""
    n = A.shape[0]
    copies, _, depths = copy_chains(A)
    depth = np.zeros(n)
    depth[copies] = depths
    scale = radius**depth
    At = A * (scale[:, None] / scale[None, :]) / radius
    source = np.argmax(A[copies] != 0.0, axis=1)
    At[copies] = 0.0
    At[copies, source] = 1.0
    response = ChainResponse(At, np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, 1)), dt)
    near = np.asarray(near, dtype=complex)
    near = near[near.imag >= 0]
    width = np.abs(np.abs(near) - radius) / radius
    near, width = near[width < 0.1], width[width < 0.1]
    local = np.angle(near)[:, None] + width[:, None] * np.array([-2, -1, -0.5, 0, 0.5, 1, 2])
    om = np.concatenate([np.linspace(0.0, math.pi / dt, COUNT_GRID_POINTS), local.ravel() / dt])
    om = np.unique(np.clip(om, 0.0, math.pi / dt))
    phase = response.characteristic_phase(om)
    for _ in range(MAX_REFINEMENTS):
        step = np.abs(_wrap(np.diff(phase)))
        bad = (step > MAX_PHASE_STEP_RAD) & (np.diff(om) > 1e-12 * np.maximum(om[1:], 1.0))
        if not bad.any():
            return _count(-np.sum(_wrap(np.diff(phase))) / math.pi)
        mids = 0.5 * (om[:-1] + om[1:])[bad]
        if max_points is not None and om.size + mids.size > max_points:
            return None
        order = np.argsort(np.concatenate([om, mids]), kind="stable")
        om = np.concatenate([om, mids])[order]
        phase = np.concatenate([phase, response.characteristic_phase(mids)])[order]
    return None


def _arnoldi(A, k: int):
    """The ``k`` eigenpairs of largest modulus by ARPACK (a fixed start vector: the same answer
    every run); None when ARPACK fails."""
    n = A.shape[0]
    As = scipy.sparse.csr_matrix(A)
    for factor in ARNOLDI_BASIS_FACTORS:
        try:
            return scipy.sparse.linalg.eigs(
                As,
                k=k,
                ncv=min(factor * k, n - 1),
                which="LM",
                tol=0.0,
                maxiter=ARNOLDI_MAX_RESTARTS,
                v0=np.random.default_rng(0).standard_normal(n),
            )
        except scipy.sparse.linalg.ArpackError:
            continue
    return None


def _arnoldi_leading(A, dt, k: int):
    """``(z, V, partial)``: the eigenpairs of largest modulus that ARPACK converges within
    :data:`LARGE_ARNOLDI_RESTARTS` restarts of ``k`` asked (a leading set: ARPACK converges
    the outermost first), each polished by Newton on the copies-eliminated ``S(z)``
    (:meth:`ChainResponse.eigenpair`), ``partial`` when fewer than ``k`` converged; None
    when fewer than two did. For loops too
    large for a dense solve, where the wake's ring of eigenvalues just inside the structural
    modes stalls a full convergence of ``k``."""
    n = A.shape[0]
    try:
        z, V = scipy.sparse.linalg.eigs(
            scipy.sparse.csr_matrix(A),
            k=k,
            ncv=min(3 * k, n - 1),
            which="LM",
            tol=LARGE_ARNOLDI_TOL,
            maxiter=LARGE_ARNOLDI_RESTARTS,
            v0=np.random.default_rng(0).standard_normal(n),
        )
    except scipy.sparse.linalg.ArpackNoConvergence as stalled:
        z, V = stalled.eigenvalues, stalled.eigenvectors
    except scipy.sparse.linalg.ArpackError:
        return None
    if z.size < 2:
        return None
    partial = z.size < k
    response = ChainResponse(A, np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, 1)), dt)
    zs, vs = [], []
    for z0, v0 in zip(z, V.T, strict=True):
        pair = response.eigenpair(z0, v0)
        if pair is None or abs(pair[0] - z0) > 1e-6 * abs(z0):
            return None  # Newton left the Ritz value: not a converged pair
        zs.append(pair[0])
        vs.append(pair[1])
    return np.array(zs), np.array(vs).T, partial


#: Two tracked eigenvalues closer than this (relative) are one found twice.
TRACK_DISTINCT_RTOL = 1e-8


def _tracked(A, dt, start):
    """Eigenpairs of ``A`` continued from ``start`` (n, k): the Rayleigh-Ritz pairs of ``A`` on
    the span of ``start`` (a neighbouring loop's outer eigenvectors), each refined by Newton's
    method on the copies-eliminated ``S(z)`` (:meth:`ChainResponse.eigenpair`); conjugates
    added, a value found twice kept once. None when nothing converged. Whether the pairs are
    *all* the outer ones is not decided here: :func:`_outer_spectrum` counts them."""
    n = A.shape[0]
    Q = np.linalg.qr(np.asarray(start, dtype=complex))[0]
    Asp = scipy.sparse.csr_matrix(A)
    theta, Y = np.linalg.eig(Q.conj().T @ (Asp @ Q))
    response = ChainResponse(A, np.zeros((n, 1)), np.zeros((1, n)), np.zeros((1, 1)), dt)
    zs, vs = [], []
    for th, y in zip(theta, (Q @ Y).T, strict=True):
        if th.imag < -TRACK_DISTINCT_RTOL * abs(th):
            continue  # its conjugate is continued
        pair = response.eigenpair(th, y)
        if pair is None:
            continue
        z, v = pair
        if abs(z.imag) <= TRACK_DISTINCT_RTOL * abs(z):
            z, v = complex(z.real), v.real.astype(complex) / np.linalg.norm(v.real)
        if any(abs(z - w) <= TRACK_DISTINCT_RTOL * abs(z) for w in zs):
            continue
        zs.append(z)
        vs.append(v)
        if z.imag != 0.0:
            zs.append(z.conjugate())
            vs.append(v.conj())
    if not zs:
        return None
    return np.array(zs), np.array(vs).T


def _outer_spectrum(A, dt, max_radius: float, start=None):
    """``(z, V, r, method, z_all, V_all)``: every eigenvalue of ``A`` outside a circle
    ``|z| = r`` and its vector, None when that is not verified; ``z_all, V_all`` every pair
    found (the start of the next loop's tracking).

    The pairs: continued from ``start`` (a neighbouring loop's ``V_all``, :func:`_tracked`,
    ``method = "tracked"``) when given, else (or when that is not verified) the
    :data:`ARNOLDI_EIGENVALUES` largest in modulus by Arnoldi (``"arnoldi"``). Either way
    ``r <= max_radius`` is placed in the widest relative gap of their moduli past the first
    half, and the argument principle (:func:`_outside_count`) must count exactly the ``j``
    found outside it (so none is missing: a pair tracked to the wrong eigenvalue, or an
    eigenvalue that came from inside the circle, makes the count disagree), and each pair's
    residual must be at rounding level."""
    n = A.shape[0]
    k = min(ARNOLDI_EIGENVALUES, n - 2)
    if start is not None and np.shape(start)[0] == n and np.shape(start)[1] > 0:
        found = _tracked(A, dt, start)
        if found is not None:
            verified = _verified(A, dt, max_radius, *found, max_points=MAX_TRACKED_COUNT_POINTS)
            if verified is not None:
                return (*verified, "tracked", *found)
    if n >= DENSE_MAX_STATES:
        found = _arnoldi_leading(A, dt, k)
        if found is None:
            return None
        verified = _verified_leading(A, dt, max_radius, *found)
        return None if verified is None else (*verified, "arnoldi", *found[:2])
    found = _arnoldi(A, k)
    if found is None:
        return None
    verified = _verified(A, dt, max_radius, *found)
    return None if verified is None else (*verified, "arnoldi", *found)


def _verified(A, dt, max_radius, z, V, max_points=None):
    """``(z_out, V_out, r)`` of :func:`_outer_spectrum` from the pairs ``z, V``, or None."""
    order = np.argsort(-np.abs(z), kind="stable")
    z, V = z[order], V[:, order]
    m = np.abs(z)
    if m.size < 2:
        return None
    gaps = (m[:-1] - m[1:]) / np.maximum(m[:-1], 1e-300)
    gaps[: m.size // 2] = 0.0
    gaps[np.sqrt(m[:-1] * m[1:]) > max_radius] = 0.0
    j = int(np.argmax(gaps))  # z[:j + 1] outside the circle
    if gaps[j] < 1e-3:
        return None
    residual = np.linalg.norm(A @ V[:, : j + 1] - V[:, : j + 1] * z[: j + 1], axis=0)
    if np.any(residual > 1e-8 * np.linalg.norm(A, 1) * np.linalg.norm(V[:, : j + 1], axis=0)):
        return None
    radius = math.sqrt(m[j] * m[j + 1])
    if _outside_count(A, dt, radius, z, max_points) != j + 1:
        return None
    return z[: j + 1], V[:, : j + 1], radius


def _verified_leading(A, dt, max_radius, z, V, partial: bool):
    """``(z_out, V_out, r)`` from the leading pairs of a large loop (:func:`_arnoldi_leading`),
    or None. The circle is the smallest that the pairs can prove: :data:`LEADING_GAP` inside
    the smallest modulus when ARPACK stopped short of ``k`` (the pairs are the outermost,
    the next eigenvalue unknown), then each gap of at least that size between consecutive
    moduli, smallest radius first; the first whose argument-principle count equals the pairs
    outside it is taken (at most :data:`LEADING_CANDIDATES` counts)."""
    order = np.argsort(-np.abs(z), kind="stable")
    z, V = z[order], V[:, order]
    m = np.abs(z)
    gaps = (m[:-1] - m[1:]) / np.maximum(m[:-1], 1e-300)
    candidates = [(j, math.sqrt(m[j] * m[j + 1])) for j in np.flatnonzero(gaps >= LEADING_GAP)]
    candidates = candidates[::-1]
    if partial:
        candidates.insert(0, (m.size - 1, float(m[-1] * (1.0 - LEADING_GAP))))
    candidates = [(j, r) for j, r in candidates if r <= max_radius][:LEADING_CANDIDATES]
    scale = np.linalg.norm(A, 1)
    for j, radius in candidates:
        residual = np.linalg.norm(A @ V[:, : j + 1] - V[:, : j + 1] * z[: j + 1], axis=0)
        if np.any(residual > 1e-8 * scale * np.linalg.norm(V[:, : j + 1], axis=0)):
            continue
        if _outside_count(A, dt, radius, z) == j + 1:
            return z[: j + 1], V[:, : j + 1], radius
    return None


def inner_damping_bound(radius: float) -> float:
    """The least damping ratio of any eigenvalue strictly inside ``|z| = radius < 1``.

    ``s = ln z / dt`` with ``ln |z| < ln r`` and ``|arg z| <= pi`` has ``zeta = -Re s / |s|
    = -ln|z| / hypot(ln|z|, arg z) > -ln r / hypot(ln r, pi)`` (increasing in ``-ln|z|``,
    decreasing in ``|arg z|``). So when the least damping among the eigenvalues outside the
    circle is at most this bound, no eigenvalue inside can hold the every-mode minimum.

    Parameters
    ----------
    radius : float
        Circle radius, ``0 < radius < 1``.

    Returns
    -------
    float

    Examples
    --------
    >>> import math
    >>> from aeroservo.design.certificate import inner_damping_bound
    >>> r = 0.89
    >>> bound = inner_damping_bound(r)
    >>> z = r * (1 - 1e-12) * complex(-1.0, 1e-9)  # just inside, at the Nyquist angle
    >>> zeta = -math.log(abs(z)) / abs(complex(math.log(abs(z)), math.atan2(z.imag, z.real)))
    >>> round(bound, 6), bool(zeta > bound)
    (0.037068, True)
    """
    x = -math.log(radius)
    return x / math.hypot(x, math.pi)


def _modes(z, V, dt, n_wing, select_modes, flutter_reference) -> dict:
    """Damping and flutter branch of the eigenvalues ``z`` (vectors ``V``)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(z.astype(complex)) / dt
    if select_modes is not None:
        mask = np.asarray(select_modes(z, V[:n_wing]), dtype=bool)
    else:
        mask = (np.abs(s) <= 0.2 * math.pi / dt) & (z.imag >= 0)
    s_ae = s[mask]
    zeta_min = float(np.min(damping_ratio(s_ae))) if s_ae.size else math.nan
    fb_zeta = fb_freq = math.nan
    if flutter_reference is not None:
        idx, ref = flutter_reference
        W = V[np.asarray(idx)][:, mask]
        W = W / np.maximum(np.linalg.norm(W, axis=0), 1e-300)
        r = np.asarray(ref, dtype=complex)
        ov = np.abs(r.conj() @ W) / max(np.linalg.norm(r), 1e-300)
        k = int(np.argmax(ov))
        fb_zeta, fb_freq = float(damping_ratio(s_ae[k])), float(abs(s_ae[k]))
    return {
        "spectral_radius": float(np.max(np.abs(z))),
        "eigenvalues_z": z,
        "aeroelastic_s": s_ae,
        "min_damping_ratio": zeta_min,
        "flutter_branch_damping_ratio": fb_zeta,
        "flutter_branch_frequency_rad_s": fb_freq,
    }


def _closed_loop_modes(A_cl, dt, n_wing, select_modes, flutter_reference, start=None) -> dict:
    """The eigenvalue part of a certificate. A mostly shift-register loop of at least
    :data:`ARNOLDI_MIN_STATES` states: the eigenvalues outside a circle ``r``
    (:func:`_outer_spectrum`: tracked from ``start`` or by Arnoldi, verified by the argument
    principle), kept when they provably hold the answer: without a selector
    ``r <= exp(-0.2 pi)``, inside the default band's disk ``|ln z| <= 0.2 pi``, so the band
    is complete; with one, the least damping of the chosen modes must be at most
    :func:`inner_damping_bound` of ``r``. Otherwise (and for every other loop) every
    eigenvalue, dense LAPACK. ``eigenvalue_method`` says which. With ``start`` (an array,
    possibly of no columns) ``outer_pairs`` holds the pairs found (the next loop's start;
    the dense path's :data:`ARNOLDI_EIGENVALUES` of largest modulus), else None."""
    track = start is not None
    need_vectors = select_modes is not None or flutter_reference is not None or track
    n = A_cl.shape[0]
    if n >= ARNOLDI_MIN_STATES and copy_chains(A_cl)[0].size >= CHAIN_SHARE * n:
        max_radius = 1.0 if select_modes is not None else math.exp(-0.2 * math.pi)
        outer = _outer_spectrum(A_cl, dt, max_radius, start)
        if outer is not None:
            z, V, radius, method, z_all, V_all = outer
            modes = _modes(z, V, dt, n_wing, select_modes, flutter_reference)
            least, bound = modes["min_damping_ratio"], inner_damping_bound(radius)
            large = n >= DENSE_MAX_STATES and select_modes is not None
            # a large loop's selector sees only the outer pairs, so it may choose more than
            # among all (a rank-based choice: "the n largest shares"): a lower bound then
            exact = select_modes is None or (least <= bound and not large)
            if exact or large:
                return dict(
                    modes,
                    min_damping_ratio=least if exact else float(np.nanmin([least, bound])),
                    min_damping_exact=exact,
                    least_found_damping_ratio=least,
                    eigenvalue_method=method,
                    eigenvalue_circle_radius=radius,
                    outer_pairs=(z_all, V_all) if track else None,
                )
    if need_vectors:
        z, V = np.linalg.eig(A_cl)
    else:
        z, V = np.linalg.eigvals(A_cl), None
    modes = _modes(z, V, dt, n_wing, select_modes, flutter_reference)
    pairs = None
    if track:
        top = np.argsort(-np.abs(z), kind="stable")[: min(ARNOLDI_EIGENVALUES, z.size)]
        pairs = (z[top], V[:, top])
    return dict(
        modes,
        min_damping_exact=True,
        least_found_damping_ratio=modes["min_damping_ratio"],
        eigenvalue_method="dense",
        eigenvalue_circle_radius=0.0,
        outer_pairs=pairs,
    )
