r"""Certificate of a designed controller on one (full-order) design plant.

After any synthesis the loop is closed on the **full-order** plant (the same closed-loop
formula as the synthesis, :func:`aeroservo.design.closed_loop.closed_loop_matrices`) and
checked with exact numbers:

- every closed-loop eigenvalue (dense LAPACK), the spectral radius, ``s = ln z / dt`` and the
  damping ratio ``zeta = -Re s / |s|``;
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
- disk margins (balanced, skew 0, the formula of ``control.disk_margins``) on the same
  frequency grid up to the Nyquist frequency ``pi / dt``.

The frequency grid is log-spaced from ``1e-2`` rad/s to ``pi/dt``; crossings are located by
nested grids between the bracketing grid points (four levels of 48 points). The plant's
frequency response comes from one complex Schur form of its state matrix per plant
(:class:`aeroservo.lti.frequency.SchurResponse`, O(n^2) per frequency), the controller's from
its small realisation: python-control's ``frequency_response`` of the full-order loop cost
~10 ms per frequency at 1100 states (SLICOT TB05AD is handed the whole matrix at every
frequency) and was 70 % of a design's time; the two agree to 1e-8 (tests/lti).
"""

from __future__ import annotations

import dataclasses
import math

import control as ct
import numpy as np

from aeroservo.design.closed_loop import closed_loop_matrices
from aeroservo.lti.frequency import SchurResponse, disk_margins_from_response
from aeroservo.lti.tracking import damping_ratio

__all__ = [
    "Certificate",
    "certify",
    "loop_at_actuator",
    "loop_margins",
    "loop_response",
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
    eigenvalues_z : ndarray, complex, all closed-loop eigenvalues
    aeroelastic_s : ndarray, complex, the aeroelastic eigenvalues ``s`` [1/s]
    min_damping_ratio : float
        Of the aeroelastic modes.
    flutter_branch_damping_ratio, flutter_branch_frequency_rad_s : float
        NaN without a flutter reference.
    gain_margin_low_db, gain_margin_high_db : float
        ``20 log10 k_low`` (-inf: none) and ``20 log10 k_high`` (+inf: none).
    phase_margin_deg : float
    disk_margin, disk_gain_margin_db, disk_phase_margin_deg : float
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

        return {
            "speed_m_s": self.speed_m_s,
            "stable": self.stable,
            "spectral_radius": self.spectral_radius,
            "min_damping_ratio": num(self.min_damping_ratio),
            "flutter_branch_damping_ratio": num(self.flutter_branch_damping_ratio),
            "flutter_branch_frequency_rad_s": num(self.flutter_branch_frequency_rad_s),
            "gain_margin_db": num(self.gain_margin_db),
            "gain_margin_low_db": num(self.gain_margin_low_db),
            "gain_margin_high_db": num(self.gain_margin_high_db),
            "phase_margin_deg": num(self.phase_margin_deg),
            "disk_margin": num(self.disk_margin),
            "disk_gain_margin_db": num(self.disk_gain_margin_db),
            "disk_phase_margin_deg": num(self.disk_phase_margin_deg),
            "aeroelastic_modes": [
                {"frequency_rad_s": float(abs(s)), "damping_ratio": float(damping_ratio(s))}
                for s in self.aeroelastic_s
                if abs(s) > 0
            ],
        }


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


def _zoom_all(evaluate, brackets, levels: int = 4, n: int = 48):
    """Refine sign changes of ``key(L(omega))`` in the brackets ``(key, lo, hi)`` by nested
    grids, all brackets in one evaluation per level (one Hessenberg reduction in SLICOT
    TB05AD through python-control per call); four levels of 48 points shrink a bracket by
    ``47^4 = 5e6``. Returns ``L`` interpolated at each change."""
    state = [[key, lo, hi, None] for key, lo, hi in brackets]
    for _ in range(levels):
        grids = [np.linspace(lo, hi, n) for _, lo, hi, _ in state]
        if not grids:
            return []
        om = np.concatenate(grids)
        order = np.argsort(om, kind="stable")  # python-control sorts the frequencies
        values = np.empty(om.size, dtype=complex)
        values[order] = evaluate(om[order])
        for j, item in enumerate(state):
            Lz = values[j * n : (j + 1) * n]
            k = item[0](Lz)
            i = np.flatnonzero(np.sign(k[:-1]) * np.sign(k[1:]) <= 0)
            if i.size == 0:
                continue
            i0 = int(i[0])
            ka, kb = k[i0], k[i0 + 1]
            f = ka / (ka - kb) if ka != kb else 0.5
            item[1], item[2] = grids[j][i0], grids[j][i0 + 1]
            item[3] = Lz[i0] + f * (Lz[i0 + 1] - Lz[i0])
    return [item[3] for item in state]


def loop_margins(L_jw: np.ndarray, omega: np.ndarray, evaluate=None):
    """Two-sided gain margin and phase margin from the loop's frequency response.

    Parameters
    ----------
    L_jw : ndarray, shape (n_omega,), complex
        ``L(e^{j omega dt})`` of the negative-feedback loop ``1 + L``, closed loop stable.
    omega : ndarray, shape (n_omega,)
        Increasing frequencies [rad/s], the last one at (or next to) ``pi/dt``.
    evaluate : callable, optional
        ``evaluate(omega) -> L`` to refine each crossing by nested grids (a lightly damped
        open-loop pole makes ``L`` turn fast between grid points); without it crossings
        are interpolated on the grid.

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
    L = np.asarray(L_jw, dtype=complex)

    def imag(x):
        return np.asarray(x).imag

    def unit(x):
        return np.abs(np.asarray(x)) - 1.0

    brackets = []
    for key in (imag, unit):
        k = key(L)
        for i in np.flatnonzero(np.sign(k[:-1]) * np.sign(k[1:]) <= 0):
            if k[i] != k[i + 1]:
                brackets.append((key, int(i)))
    if evaluate is None:
        points = []
        for key, i in brackets:
            ka, kb = key(L[i : i + 2])
            points.append(L[i] + ka / (ka - kb) * (L[i + 1] - L[i]))
    else:
        points = _zoom_all(evaluate, [(key, omega[i], omega[i + 1]) for key, i in brackets])
    critical, pms = [], []
    for (key, _), Lc in zip(brackets, points, strict=True):
        if Lc is None:  # the sign change vanished on refinement (a grazing touch)
            continue
        if key is imag:
            if Lc.real < 0:
                critical.append(-1.0 / Lc.real)
        else:
            pm = math.degrees(math.atan2(Lc.imag, Lc.real)) + 180.0
            pms.append(abs((pm + 180.0) % 360.0 - 180.0))
    for end in (L[0], L[-1]):  # omega -> 0 and Nyquist: L is real there
        if end.real < 0 and abs(end.imag) <= 1e-6 * abs(end):
            critical.append(-1.0 / end.real)
    critical = np.array(critical)
    below, above = critical[critical < 1.0], critical[critical > 1.0]
    gm_low = 20 * math.log10(below.max()) if below.size else -math.inf
    gm_high = 20 * math.log10(above.min()) if above.size else math.inf
    pm = min(pms) if pms else math.inf
    return gm_low, gm_high, float(pm)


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


def sensor_response(plant) -> SchurResponse:
    """The command-to-sensors frequency response of ``plant`` (one Schur form; reusable).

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
    return SchurResponse(G.A, G.B, G.C, G.D, plant.dt_s)


def loop_response(response: SchurResponse, controller, omega) -> np.ndarray:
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
    Ad, Bd, Cd, Dd = (np.atleast_2d(np.asarray(M, dtype=float)) for M in controller)
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    G = response(om)[:, :, 0]  # (n_omega, n_y)
    K = np.broadcast_to(Dd.reshape(1, -1).astype(complex), G.shape).copy()
    n_c = Ad.shape[0] if Ad.size else 0
    if n_c:
        z = np.exp(1j * om * response.dt_s)
        eye = np.eye(n_c)
        Cd1, Bd2 = Cd.reshape(1, n_c), Bd.reshape(n_c, -1)
        for i, zi in enumerate(z):
            K[i] += (Cd1 @ np.linalg.solve(zi * eye - Ad, Bd2)).reshape(-1)
    return -np.sum(K * G, axis=1)


def certify(
    plant,
    controller,
    *,
    select_modes=None,
    flutter_reference=None,
    n_frequencies: int = 1500,
    closed_loop_A=None,
    response: SchurResponse | None = None,
) -> Certificate:
    """Exact eigenvalues, damping, margins and disk margins of one closed loop.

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
    response : SchurResponse, optional
        :func:`sensor_response` of ``plant`` when the caller already has it (it is the
        expensive part and does not depend on the controller).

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
    need_vectors = select_modes is not None or flutter_reference is not None
    if need_vectors:
        z, V = np.linalg.eig(A_cl)
    else:
        z, V = np.linalg.eigvals(A_cl), None
    radius = float(np.max(np.abs(z)))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.log(z.astype(complex)) / dt
    if select_modes is not None:
        mask = np.asarray(select_modes(z, V[: plant.n_wing_states]), dtype=bool)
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
    omega = frequency_grid(dt, n_frequencies)
    if response is None:
        response = sensor_response(plant)

    def evaluate(om):
        return loop_response(response, controller, om)

    L_jw = evaluate(omega)
    gm_low, gm_high, pm = loop_margins(L_jw, omega, evaluate)
    dm, dgm, dpm = disk_margins_from_response(L_jw)
    return Certificate(
        speed_m_s=plant.speed_m_s,
        dt_s=dt,
        stable=radius < 1.0,
        spectral_radius=radius,
        eigenvalues_z=z,
        aeroelastic_s=s_ae,
        min_damping_ratio=zeta_min,
        flutter_branch_damping_ratio=fb_zeta,
        flutter_branch_frequency_rad_s=fb_freq,
        gain_margin_low_db=gm_low,
        gain_margin_high_db=gm_high,
        phase_margin_deg=pm,
        disk_margin=float(dm),
        disk_gain_margin_db=float(dgm),
        disk_phase_margin_deg=float(dpm),
    )
