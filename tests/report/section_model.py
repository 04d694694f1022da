"""A physically meaningful report data set: a pitch-plunge typical section with an aileron.

(Not a conftest.py: tests/aero imports its conftest by name; a second one would shadow it.)

Quasi-steady strip aerodynamics (lift slope 2 pi at the quarter chord, plunge and pitch-rate
downwash, the non-circulatory pitch damping), a first-order actuator and the thesis's kind of
law, aileron = g_h * plunge rate + g_a * pitch rate. Everything in the report is computed here
with numpy: tracked eigenvalues versus speed (open loop flutters near 53 m/s, the law moves it
past 80 m/s), the root locus of the gain scale, classical and disk margins from the loop
frequency response, linear and nonlinear (hardening pitch spring, actuator limits) responses
to a pitch kick, and RMS responses to a seeded first-order (Dryden-like) gust.
"""

from __future__ import annotations

import functools
import math

import numpy as np
from scipy.optimize import linear_sum_assignment

from aeroservo import signals
from aeroservo.report import (
    ActuatorUsage,
    ControllerSummary,
    FlutterBranches,
    GustRMS,
    MarginsVsSpeed,
    PlantSummary,
    Reduction,
    Report,
    ReportFiles,
    RootLocusData,
    VerificationRun,
    requirement,
    write_report,
)

RHO = 1.0572  # air density [kg/m^3] (the thesis's)
SEMICHORD = 0.5  # b [m]
MASS = 30.0  # [kg/m]
X_ALPHA = 0.1  # centre of gravity aft of the elastic axis [semichords]
A_EA = -0.2  # elastic axis aft of mid-chord [semichords]
R2_ALPHA = 0.25  # squared radius of gyration [semichords^2]
OMEGA_H, OMEGA_ALPHA = 20.0, 60.0  # uncoupled frequencies [rad/s]
TAU_ACT = 0.02  # actuator time constant [s]
C_BETA, CM_BETA = 0.6, -0.5  # flap lift effectiveness, flap moment coefficient [1]
GAINS = np.array([[-0.02, -0.05]])  # rad/(m/s), rad/(rad/s)
BETA_MAX, RATE_MAX = math.radians(15.0), math.radians(200.0)
KAPPA_ALPHA = 5.0  # cubic hardening of the pitch spring [1/rad^2]
PLUNGE, PITCH = "plunge_m", "pitch_rad"
PLUNGE_RATE, PITCH_RATE = "plunge_rate_m_s", "pitch_rate_rad_s"
UNITS = {PLUNGE: "m", PITCH: "rad", PLUNGE_RATE: "m/s", PITCH_RATE: "rad/s"}

I_ALPHA = MASS * R2_ALPHA * SEMICHORD**2
K_H, K_ALPHA = MASS * OMEGA_H**2, I_ALPHA * OMEGA_ALPHA**2
MASS_MATRIX = np.array(
    [[MASS, -MASS * X_ALPHA * SEMICHORD], [-MASS * X_ALPHA * SEMICHORD, I_ALPHA]]
)
MASS_INV = np.linalg.inv(MASS_MATRIX)
E_AC = (0.5 + A_EA) * SEMICHORD  # quarter chord ahead of the elastic axis [m]


@functools.cache
def section_matrices(speed_m_s: float):
    """x = [h, alpha, hdot, alphadot, beta]; inputs aileron command [rad], gust [m/s]."""
    v, b = speed_m_s, SEMICHORD
    q = 2.0 * math.pi * RHO * v * v * b  # lift per radian of effective angle [N/m]
    stiffness = np.array([[K_H, -q], [0.0, K_ALPHA - q * E_AC]])
    damping = np.array(
        [
            [q / v, -q * (0.5 - A_EA) * b / v],
            [
                q * E_AC / v,
                -q * E_AC * (0.5 - A_EA) * b / v + math.pi * RHO * v * b**3 * (0.5 - A_EA),
            ],
        ]
    )
    flap = np.array([q * C_BETA, q * C_BETA * E_AC + 2.0 * RHO * v * v * b * b * CM_BETA])
    gust = np.array([q / v, q * E_AC / v])
    minv = MASS_INV
    A = np.zeros((5, 5))
    A[0:2, 2:4] = np.eye(2)
    A[2:4, 0:2] = -minv @ stiffness
    A[2:4, 2:4] = -minv @ damping
    A[2:4, 4] = minv @ flap
    A[4, 4] = -1.0 / TAU_ACT
    B = np.zeros((5, 2))
    B[4, 0] = 1.0 / TAU_ACT
    B[2:4, 1] = minv @ gust
    C = np.zeros((2, 5))
    C[0, 2] = C[1, 3] = 1.0  # plunge rate, pitch rate
    return A, B, C


def closed_loop(speed_m_s: float, scale: float = 1.0) -> np.ndarray:
    A, B, C = section_matrices(speed_m_s)
    return A + scale * np.outer(B[:, 0], GAINS[0] @ C)


def _track(eigs: list[np.ndarray]) -> np.ndarray:
    """Order each row's eigenvalues to continue the previous row (smallest total jump)."""
    out = [eigs[0]]
    for ev in eigs[1:]:
        _, order = linear_sum_assignment(np.abs(out[-1][:, None] - ev[None, :]))
        out.append(ev[order])
    return np.array(out)


def branches(speeds: np.ndarray, scale: float, label: str) -> FlutterBranches:
    s = _track([np.linalg.eigvals(closed_loop(v, scale)) for v in speeds])
    first = s[0]
    keep = [j for j in np.argsort(np.abs(first)) if first[j].imag > 1e-6][:2]
    s = s[:, keep]
    zeta = -s.real / np.abs(s)
    crossing = np.flatnonzero(((zeta[:-1] >= 0) & (zeta[1:] < 0)).any(axis=1))
    vf = wf = None
    if crossing.size:
        i = crossing[0]
        jb = int(np.argmax((zeta[i] >= 0) & (zeta[i + 1] < 0)))
        frac = zeta[i, jb] / (zeta[i, jb] - zeta[i + 1, jb])
        vf = float(speeds[i] + frac * (speeds[i + 1] - speeds[i]))
        wf = float(np.abs(s[i, jb]) + frac * (np.abs(s[i + 1, jb]) - np.abs(s[i, jb])))
    return FlutterBranches(speeds, np.abs(s), zeta, ("plunge", "pitch"), vf, wf, label)


OMEGA_GRID = np.logspace(-1, 3.3, 6000)  # frequency grid of the margin search [rad/s]


def loop_margins(speed_m_s: float, omega=OMEGA_GRID):
    """Classical and disk margins with the loop broken at the actuator command."""
    if np.linalg.eigvals(closed_loop(speed_m_s)).real.max() >= 0:
        return (math.nan,) * 5
    A, B, C = section_matrices(speed_m_s)
    lam, vec = np.linalg.eig(A)  # G(jw) = K C V (jw - lam)^-1 V^-1 B, modal sum
    left, right = GAINS[0] @ C @ vec, np.linalg.solve(vec, B[:, 0])
    g = ((left * right)[None, :] / (1j * omega[:, None] - lam[None, :])).sum(axis=1)
    loop = -g  # negative-feedback convention: u = K y = -L u
    phase = np.unwrap(np.angle(loop))
    gms = []
    for i in np.flatnonzero(np.diff(np.floor((phase - np.pi) / (2 * np.pi)))):
        gms.append(abs(20.0 * math.log10(1.0 / abs(loop[i]))))
    pms = [
        abs(math.degrees(np.angle(-loop[i])))
        for i in np.flatnonzero(np.diff(np.sign(np.abs(loop) - 1.0)))
    ]
    alpha = 1.0 / np.max(np.abs(1.0 / (1.0 + loop) - 0.5))
    disk_gm = 20.0 * math.log10((1 + alpha / 2) / (1 - alpha / 2)) if alpha < 2 else math.inf
    disk_pm = math.degrees(2.0 * math.atan(alpha / 2))
    return (min(gms, default=math.inf), min(pms, default=math.inf), alpha, disk_gm, disk_pm)


def _rhs(speed_m_s: float, x: np.ndarray, gust: float, nonlinear: bool, closed: bool):
    A, B, C = section_matrices(speed_m_s)
    command = float(GAINS[0] @ C @ x) if closed else 0.0
    dx = A @ x + B[:, 0] * command + B[:, 1] * gust
    if nonlinear:
        dx[2:4] -= MASS_INV[:, 1] * (K_ALPHA * KAPPA_ALPHA * x[1] ** 3)
        dx[4] = np.clip(dx[4], -RATE_MAX, RATE_MAX)
    return dx


def march(speed_m_s, n_steps, dt_s, *, nonlinear, closed=True, x0=None, gust=None):
    """RK4 with the gust held over each step; returns (n_steps, 5) states."""
    x = np.zeros(5) if x0 is None else np.array(x0, float)
    out = np.empty((n_steps, 5))
    for k in range(n_steps):
        out[k] = x
        w = 0.0 if gust is None else gust[k]
        k1 = _rhs(speed_m_s, x, w, nonlinear, closed)
        k2 = _rhs(speed_m_s, x + 0.5 * dt_s * k1, w, nonlinear, closed)
        k3 = _rhs(speed_m_s, x + 0.5 * dt_s * k2, w, nonlinear, closed)
        k4 = _rhs(speed_m_s, x + dt_s * k3, w, nonlinear, closed)
        x = x + dt_s / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if nonlinear:
            x[4] = np.clip(x[4], -BETA_MAX, BETA_MAX)
    return out


def fitted_damping(t: np.ndarray, y: np.ndarray) -> float:
    """Logarithmic decrement of successive positive peaks."""
    i = np.flatnonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]) & (y[1:-1] > 0)) + 1
    if i.size < 3:
        return math.nan
    delta = np.mean(np.log(y[i[:-1]] / y[i[1:]]))
    return float(delta / math.sqrt(4 * math.pi**2 + delta**2))


def verification_run(speed_m_s: float, dt_s: float = 0.002, n_steps: int = 750):
    x0 = [0.0, math.radians(2.0), 0.0, 0.0, 0.0]
    t = dt_s * np.arange(n_steps)
    lin = march(speed_m_s, n_steps, dt_s, nonlinear=False, x0=x0)
    non = march(speed_m_s, n_steps, dt_s, nonlinear=True, x0=x0)
    ev = np.linalg.eigvals(closed_loop(speed_m_s))
    osc = ev[ev.imag > 1e-6]
    z_lin = float(np.min(-osc.real / np.abs(osc)))
    z_non = fitted_damping(t, non[:, 1])
    names = (PLUNGE, PITCH, signals.AILERON_DEFLECTION)
    run = VerificationRun(
        name=f"{speed_m_s:g} m/s, pitch kick",
        speed_m_s=speed_m_s,
        time_s=t,
        linear={n: lin[:, j] for n, j in zip(names, (0, 1, 4), strict=True)},
        nonlinear={n: non[:, j] for n, j in zip(names, (0, 1, 4), strict=True)},
        disturbance="pitch kick 2 deg",
        linear_damping_ratio=z_lin,
        nonlinear_damping_ratio=z_non,
        frequency_rad_s=float(np.abs(osc[np.argmin(-osc.real / np.abs(osc))])),
        passed=bool(abs(z_lin - z_non) <= 0.01 and z_non > 0),
        units=UNITS,
    )
    rate = np.gradient(non[:, 4], t)
    return run, float(np.max(np.abs(non[:, 4]))), float(np.max(np.abs(rate)))


def gust_rms(speed_m_s: float, dt_s: float = 0.004, n_steps: int = 1500, seed: int = 3):
    """Seeded first-order gust, scale length 20 m, intensity 1 m/s."""
    rng = np.random.default_rng(seed)
    a = math.exp(-speed_m_s * dt_s / 20.0)
    w = np.empty(n_steps)
    w[0] = 0.0
    for k in range(1, n_steps):
        w[k] = a * w[k - 1] + math.sqrt(1 - a * a) * rng.standard_normal()
    sigs = (PLUNGE, PITCH, "spring_force_N")
    rms = []
    for closed in (False, True):
        x = march(speed_m_s, n_steps, dt_s, nonlinear=True, closed=closed, gust=w)[n_steps // 5 :]
        rms.append([np.std(x[:, 0]), np.std(x[:, 1]), K_H * np.std(x[:, 0])])
    return GustRMS(
        case="first-order gust, σ 1 m/s, L 20 m, seed 3",
        speed_m_s=speed_m_s,
        signals=sigs,
        open_loop_rms=rms[0],
        closed_loop_rms=rms[1],
        source="nonlinear section model",
        units={**UNITS, "spring_force_N": "N"},
    )


def build_report() -> Report:
    speeds = np.linspace(20.0, 100.0, 41)
    ol = branches(speeds, 0.0, "open loop")
    cl = branches(speeds, 1.0, "closed loop")
    margin_speeds = np.linspace(30.0, 90.0, 7)
    m = np.array([loop_margins(v) for v in margin_speeds])
    margins = MarginsVsSpeed(margin_speeds, m[:, 0], m[:, 1], m[:, 2], m[:, 3], m[:, 4], 6.0, 45.0)
    scales = np.linspace(0.0, 2.0, 81)
    locus = RootLocusData(
        scales, _track([np.linalg.eigvals(closed_loop(65.0, k)) for k in scales]), speed_m_s=65.0
    )
    runs, peaks = [], []
    for v in (45.0, 65.0, 80.0):
        run, peak, rate = verification_run(v)
        runs.append(run)
        peaks.append((peak, rate))
    peaks = np.array(peaks)
    actuator = ActuatorUsage(
        tuple(r.name for r in runs), peaks[:, 0], peaks[:, 1], BETA_MAX, RATE_MAX
    )
    design = (45.0, 65.0, 80.0)
    cl_at = branches(np.array(design), 1.0, "closed loop")
    finite = np.isfinite(m[:, 0])
    ratio = (cl.flutter_speed_m_s or math.inf) / ol.flutter_speed_m_s
    reqs = (
        requirement(
            "closed-loop / open-loop flutter speed",
            achieved=ratio,
            required=1.5,
            unit="1",
            where="linear models",
        ),
        requirement(
            "flutter branch damping ratio",
            achieved=float(cl_at.damping_ratio[:, 1].min()),
            required=0.03,
            unit="1",
            where="worst over 45, 65, 80 m/s",
        ),
        requirement(
            "gain margin at the actuator input",
            achieved=float(m[finite, 0].min()),
            required=6.0,
            unit="dB",
            where="worst stable speed, 30–90 m/s",
        ),
        requirement(
            "phase margin at the actuator input",
            achieved=float(np.nanmin(m[:, 1])),
            required=45.0,
            unit="deg",
            where="worst stable speed, 30–90 m/s",
        ),
        requirement(
            "peak aileron deflection",
            achieved=float(peaks[:, 0].max()),
            required=BETA_MAX,
            unit="rad",
            sense="<=",
            where="all runs",
        ),
        requirement(
            "nonlinear vs linear damping difference",
            achieved=max(abs(r.linear_damping_ratio - r.nonlinear_damping_ratio) for r in runs),
            required=0.01,
            unit="1",
            sense="<=",
            where="all runs",
        ),
        requirement(
            "RMS gust response",
            achieved=None,
            required=0.8,
            unit="1",
            sense="<=",
            where="von Kármán gust, not run in this data set",
        ),
    )
    return Report(
        title="Flutter-suppression clearance — typical section",
        case_name="typical-section-test",
        created_utc="2026-12-15T07:00:00Z",
        summary="Two-gain velocity feedback (plunge rate, pitch rate) on a pitch-plunge "
        "typical section with a trailing-edge aileron, designed on the linear model and "
        "verified in the nonlinear section model with actuator limits.",
        spec={
            "structure": "velocity",
            "sensors": [PLUNGE_RATE, PITCH_RATE],
            "design": {"speeds_m_s": list(design)},
            "requirements": {
                "min_flutter_damping_ratio": 0.03,
                "gain_margin_db": 6.0,
                "phase_margin_deg": 45.0,
                "note": "<b>escaped</b> & kept",
            },
        },
        plant=PlantSummary(
            description="Quasi-steady typical section, first-order actuator (20 ms).",
            inputs=(signals.AILERON_COMMAND, signals.GUST_VELOCITY),
            measured_outputs=(PLUNGE_RATE, PITCH_RATE),
            performance_outputs=(PLUNGE, PITCH),
            dt_s=0.0,
            reductions=tuple(Reduction(v, 5, 5, int(v > 53.5) * 2, 0.0) for v in design),
            units=UNITS,
        ),
        controller=ControllerSummary(
            kind="velocity", sensors=(PLUNGE_RATE, PITCH_RATE), gains=GAINS, units=UNITS
        ),
        requirements=reqs,
        open_loop_flutter=ol,
        closed_loop_flutter=cl,
        root_loci=(locus,),
        margins=margins,
        runs=tuple(runs),
        gust_rms=(gust_rms(45.0),),
        actuator=actuator,
        stage_seconds={"design": 0.8, "closed-loop flutter sweep": 0.3, "verification": 2.1},
        notes=("Synthetic test data: every number is computed from the section model.",),
    )


@functools.cache
def section_report() -> Report:
    """The report built once per test session (both test modules share it)."""
    return build_report()


_WRITTEN: dict = {}


def written_report(tmp_path_factory) -> ReportFiles:
    """The section report written once per session into a pytest temporary directory."""
    if "files" not in _WRITTEN:
        _WRITTEN["files"] = write_report(section_report(), tmp_path_factory.mktemp("report"))
    return _WRITTEN["files"]
