r"""Gust-load alleviation as a design objective with constraints (issue 22 item 4).

On a discrete linear closed loop (reduced or full order, the march's step) with the gust
input ``gust_velocity_m_s`` and the outputs ``root_bending_moment_N_m`` and ``tip_twist_rad``
(:mod:`aeroservo.signals`), and each surface's deflection, this module predicts the CS 25.341
loads without a time march of the wing:

- **Continuous turbulence, CS 25.341(b).** The von Kármán vertical spectrum (one-sided, in
  ``omega`` [rad/s], ``tau = L / V``)

  .. math::

      \Phi_w(\omega) = \frac{\sigma^2 \tau}{\pi}
          \frac{1 + \tfrac83 (1.339\, \tau\omega)^2}{(1 + (1.339\, \tau\omega)^2)^{11/6}}

  is realised by the third-order filter (:func:`von_karman_filter`)

  .. math::

      H(s) = \sigma \sqrt{k \tau}\,
          \frac{(1 + b_1 \tau s)(1 + b_2 \tau s)}{(1 + a_1 \tau s)(1 + a_2 \tau s)(1 + a_3 \tau s)},
      \qquad \Phi_w = |H(i\omega)|^2 / \pi

  driven by unit-intensity white noise (the convention of
  :func:`aeroservo.design.plant.dryden_filter`). Its coefficients
  (:data:`VON_KARMAN_FILTER`) were fitted here, minimax in ``log Phi`` over ``1e-2 <= tau
  omega <= 1e4``: a wing's modes sit at ``tau omega`` of 100 to 5000 (``L = 762 m``, 10 to
  400 rad/s, 50 to 150 m/s), where the textbook third-order form (MIL-HDBK-1797, fitted for
  flight dynamics at ``tau omega <~ 10``) falls as ``omega^-2`` against the spectrum's
  ``omega^-5/3``, 3.4 x low at ``tau omega = 1000``. Measured (tests/design/test_gla.py):
  the filter's spectrum is within 12.4 % of the exact one over the fitted band, its variance
  1.3 % above ``sigma^2``. It is discretised with a zero-order hold at the loop's step; the
  noise is a sample sequence of variance ``1 / dt`` (as the Dryden filter). The RMS of each
  output follows from the discrete Lyapunov equation of the loop with the filter in front
  (:func:`turbulence_rms`, no time series).
- **Discrete gusts, CS 25.341(a).** ``w(s) = U_ds / 2 (1 - cos(pi s / H))`` for
  ``0 <= s = V t <= 2 H``, ``U_ds = U_ref (H / 107 m)^(1/6)`` with ``U_ref`` the spec's
  reference gust velocity (true airspeed, the flight profile factor included); the peak root
  bending moment, tip twist, surface deflection and rate by a linear simulation of the loop
  (:func:`one_minus_cosine_peaks`), for every gradient of the spec; the worst gradient is
  the one of the largest closed-loop peak root bending moment.
- **The surfaces' rates** are the backward difference ``(delta_k - delta_{k-1}) / dt`` of
  the deflection, as the march forms it (one state holding the previous deflection).
- **For the synthesis** (:func:`gust_load_matrices`, :func:`gust_load_objective`,
  :func:`gust_load_constraints`): the design plant with the von Kármán filter in front of its
  gust column; on the closed loop built from it (CasADi expressions of the law's parameters,
  :func:`aeroservo.design.closed_loop.closed_loop_matrices`) the RMS follows from
  :func:`discrete_lyapunov_symbolic`, the discrete Lyapunov equation solved as one linear
  system in the ``n (n + 1) / 2`` entries of the symmetric Gramian (no decision variables,
  differentiable: CasADi's LU solve). The synthesis's own H2 term cannot carry it: its
  Gramian is the one of ``A_cl / rho`` (the decay-rate shift), and the filter's poles (at
  ``V / L`` and slower, below any decay rate the design asks) are outside that circle.

What is reported (:class:`GustLoadPrediction`) is named as :mod:`aeroservo.verify.gust_loads`
names the march's quantities: ``peak_rbm_reduction``, ``rms_rbm_reduction``,
``tip_twist_rms_ratio``, ``max_deflection_deg`` and ``max_rate_deg_s`` per surface; here
every number is the linear prediction. The linear RMS holds the whole spectrum; a march's
finite turbulence record does not hold its part below one cycle per record (the quasi-static
load, most of the variance at ``L = 762 m``), so the march's RMS is lower open loop and the
ratios differ (docs/design.md, "Gust-load alleviation").
"""

from __future__ import annotations

import dataclasses
import math

import casadi as ca
import control as ct
import numpy as np
import scipy.linalg

from aeroservo import signals
from aeroservo.errors import CaseError

__all__ = [
    "VON_KARMAN_FILTER",
    "GustLoadConstraints",
    "GustLoadPrediction",
    "GustLoadTerms",
    "design_gust_velocity_m_s",
    "discrete_lyapunov_symbolic",
    "gust_load_constraints",
    "gust_load_matrices",
    "gust_load_objective",
    "gust_load_terms",
    "one_minus_cosine_peaks",
    "predict_gust_loads",
    "turbulence_rms",
    "von_karman_filter",
    "von_karman_spectrum",
]

#: Constant of the von Kármán spectra (MIL-HDBK-1797, CS 25.341(b)):
#: sqrt(pi) Gamma(5/6) / Gamma(1/3) = 1.3390.
VON_KARMAN_A = 1.339
#: ``(k, b1, b2, a1, a2, a3)`` of the third-order von Kármán filter (module notes), fitted
#: minimax in log Phi over 1e-2 <= tau omega <= 1e4: worst |ln(Phi_filter / Phi)| 0.1171
#: with these 4-digit values (0.1169 at the fit's optimum), the variance 1.0130 sigma^2.
VON_KARMAN_FILTER = (1.124, 3.292e-2, 1.035e-3, 5.782e-4, 1.856e-2, 5.945e-1)
#: The gradient of CS 25.341(a)(5)'s reference gust velocity [m].
REFERENCE_GRADIENT_M = 107.0


def _positive(name: str, value) -> float:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not (ok and math.isfinite(value) and value > 0):
        raise CaseError(f"{name} = {value!r}: must be a finite number > 0")
    return float(value)


def von_karman_spectrum(omega_rad_s, speed_m_s: float, scale_m: float, sigma_m_s: float = 1.0):
    """The one-sided von Kármán vertical gust spectrum in time frequency (module notes).

    Parameters
    ----------
    omega_rad_s : array_like
        Frequencies [rad/s], >= 0.
    speed_m_s, scale_m, sigma_m_s : float
        ``V`` [m/s], ``L`` [m], ``sigma`` [m/s].

    Returns
    -------
    ndarray
        ``Phi_w(omega)`` [(m/s)^2 / (rad/s)]; its integral over ``[0, inf)`` is ``sigma^2``.

    Examples
    --------
    >>> import scipy.integrate
    >>> var = scipy.integrate.quad(lambda w: von_karman_spectrum(w, 65.0, 762.0), 0, 1e3,
    ...                            limit=500)[0]
    >>> round(var, 2)   # sigma = 1 m/s (the tail beyond 1000 rad/s holds 0.2 %)
    1.0
    """
    tau = _positive("scale_m", scale_m) / _positive("speed_m_s", speed_m_s)
    x = VON_KARMAN_A * tau * np.asarray(omega_rad_s, dtype=float)
    return sigma_m_s**2 * tau / math.pi * (1.0 + (8.0 / 3.0) * x**2) / (1.0 + x**2) ** (11.0 / 6.0)


def von_karman_filter(
    scale_m: float, speed_m_s: float, dt_s: float | None = None, sigma_m_s: float = 1.0
) -> ct.StateSpace:
    """The third-order shaping filter of von Kármán turbulence (module notes).

    Parameters
    ----------
    scale_m, speed_m_s : float
        Scale length ``L`` [m] (CS 25.341(b): 762 m) and speed ``V`` [m/s].
    dt_s : float, optional
        Step [s]: the filter sampled with a zero-order hold (its input a sample sequence of
        variance ``1 / dt``); None: continuous (input unit-intensity white noise).
    sigma_m_s : float
        RMS gust velocity ``sigma`` [m/s].

    Returns
    -------
    control.StateSpace
        3 states; input the white noise, output the gust velocity [m/s].

    Examples
    --------
    >>> import numpy as np
    >>> f = von_karman_filter(762.0, 65.0)
    >>> omega = np.array([0.01, 1.0, 30.0])
    >>> mag = np.abs(f(1j * omega)).ravel()
    >>> np.round(mag**2 / np.pi / von_karman_spectrum(omega, 65.0, 762.0), 2).tolist()
    [1.1, 0.92, 0.93]
    >>> von_karman_filter(762.0, 65.0, dt_s=0.004).dt
    0.004
    """
    tau = _positive("scale_m", scale_m) / _positive("speed_m_s", speed_m_s)
    _positive("sigma_m_s", sigma_m_s)
    k, b1, b2, a1, a2, a3 = VON_KARMAN_FILTER
    num = sigma_m_s * math.sqrt(k * tau) * np.polymul([b1 * tau, 1.0], [b2 * tau, 1.0])
    den = np.polymul(np.polymul([a1 * tau, 1.0], [a2 * tau, 1.0]), [a3 * tau, 1.0])
    cont = ct.ss(ct.tf(num, den))
    if dt_s is None:
        return cont
    return ct.c2d(cont, _positive("dt_s", dt_s), "zoh")


def design_gust_velocity_m_s(gradient_m: float, reference_velocity_m_s: float) -> float:
    """CS 25.341(a)(5)'s design gust velocity ``U_ds = U_ref (H / 107 m)^(1/6)`` [m/s].

    ``U_ref`` is taken as given (true airspeed, the flight profile factor included);
    :func:`aeroservo.aero.gusts.design_gust_velocity_m_s` finds it from the altitude.

    Examples
    --------
    >>> [round(design_gust_velocity_m_s(h, 17.07), 2) for h in (107.0, 9.0)]
    [17.07, 11.3]
    """
    h = float(gradient_m)
    if not (math.isfinite(h) and 9.0 - 1e-9 <= h <= 107.0 + 1e-9):
        raise CaseError(f"gradient_m = {gradient_m!r}: CS 25.341(a) gradients are 9 to 107 m")
    u_ref = _positive("reference_gust_velocity_m_s", reference_velocity_m_s)
    return u_ref * (h / REFERENCE_GRADIENT_M) ** (1.0 / 6.0)


# ------------------------------------------------------------------ numeric loops


def _surface_rows(outputs, surfaces) -> dict:
    """``{surface: output index of its deflection}``: ``aileron_deflection_rad`` for a
    one-surface loop, ``<name>_deflection_rad`` for several (as ``surface_closed_loop``)."""
    outputs = list(outputs)
    names = list(surfaces)
    rows = {}
    for name in names:
        key = signals.AILERON_DEFLECTION if len(names) == 1 else f"{name}_deflection_rad"
        if key not in outputs:
            raise CaseError(f"surfaces: the loop has no output {key!r} (outputs {outputs})")
        rows[name] = outputs.index(key)
    return rows


def _loop_matrices(loop, names, surfaces=()):
    """``A, b_w, C, d_w, dt, labels`` of the gust column and the rows ``names`` then, per
    surface, its deflection and backward-difference rate (a previous-deflection state each)."""
    if not isinstance(loop, ct.StateSpace) or not ct.isdtime(loop, strict=True):
        raise CaseError("loop must be a discrete control.StateSpace (the march's step)")
    inputs, outputs = list(loop.input_labels), list(loop.output_labels)
    if signals.GUST_VELOCITY not in inputs:
        raise CaseError(f"loop inputs {inputs} hold no {signals.GUST_VELOCITY!r}")
    for name in names:
        if name not in outputs:
            raise CaseError(f"loop outputs {outputs} hold no {name!r}")
    A, B, C, D = (np.asarray(M, dtype=float) for M in (loop.A, loop.B, loop.C, loop.D))
    g = inputs.index(signals.GUST_VELOCITY)
    b, d = B[:, [g]], D[:, [g]]
    rows = [outputs.index(n) for n in names]
    defl = list(_surface_rows(outputs, surfaces).values()) if surfaces else []
    n, m = A.shape[0], len(defl)
    dt = float(loop.dt)
    A2 = np.zeros((n + m, n + m))
    A2[:n, :n] = A
    b2 = np.vstack([b, d[defl]]) if m else b
    C2, d2 = [C[rows], np.zeros((len(rows), m))], [d[rows]]
    for j, r in enumerate(defl):
        A2[n + j, :n] = C[r]  # p_{k+1} = delta_k
        prev = np.zeros((1, m))
        prev[0, j] = 1.0
        C2 += [np.hstack([C[[r]], np.zeros((1, m))]), np.hstack([C[[r]], -prev]) / dt]
        d2 += [d[[r]], d[[r]] / dt]
    C2 = np.vstack([np.hstack(C2[:2]), *C2[2:]]) if m else C2[0]
    labels = names + [f"{s}_{q}" for s in surfaces for q in ("deflection_rad", "rate_rad_s")]
    return A2, b2, C2, np.vstack(d2), dt, labels


def _radius(A) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


def turbulence_rms(
    loop: ct.StateSpace,
    outputs,
    *,
    speed_m_s: float,
    scale_m: float = 762.0,
    sigma_m_s: float = 1.0,
    surfaces=(),
) -> dict:
    """RMS outputs of a discrete loop in von Kármán turbulence (a discrete Lyapunov solve).

    Parameters
    ----------
    loop : control.StateSpace
        Discrete, input ``gust_velocity_m_s`` [m/s] (a physical gust, held over each step;
        its other inputs are not driven), the named outputs.
    outputs : sequence of str
        Output names.
    speed_m_s, scale_m, sigma_m_s : float
        ``V`` [m/s], the scale length ``L`` [m], the RMS gust ``sigma`` [m/s].
    surfaces : sequence of str
        Surface names: adds ``<name>_deflection_rad`` and ``<name>_rate_rad_s`` (the
        backward difference) per surface (the loop's ``aileron_deflection_rad`` for one).

    Returns
    -------
    dict
        ``{output: RMS}`` in the outputs' units; ``inf`` for an unstable loop.

    Examples
    --------
    A first-order lag ``y' = (w - y) / T`` (T = 0.1 s, sampled at 1 ms) in turbulence of
    ``sigma`` 2 m/s at 50 m/s, ``L = 100 m``: about a tenth of the von Kármán variance lies
    above the lag's corner ``1/T`` (``tau omega > 20``), so the lag passes about 0.9 of it:

    >>> import control as ct
    >>> lag = ct.sample_system(ct.ss(-10.0, 10.0, 1.0, 0.0, inputs=["gust_velocity_m_s"],
    ...                              outputs=["tip_twist_rad"]), 0.001)
    >>> rms = turbulence_rms(lag, ["tip_twist_rad"], speed_m_s=50.0, scale_m=100.0,
    ...                      sigma_m_s=2.0)
    >>> round(rms["tip_twist_rad"], 2)
    1.88
    """
    A, b, C, d, dt, labels = _loop_matrices(loop, list(outputs), surfaces)
    shaped = von_karman_filter(scale_m, speed_m_s, dt, sigma_m_s)
    Af, Bf, Cf, Df = (
        np.atleast_2d(np.asarray(M, dtype=float)) for M in (shaped.A, shaped.B, shaped.C, shaped.D)
    )
    if _radius(A) >= 1.0:
        return dict.fromkeys(labels, math.inf)
    scale = 1.0 / math.sqrt(dt)
    n, nf = A.shape[0], Af.shape[0]
    Aa = np.block([[A, b @ Cf], [np.zeros((nf, n)), Af]])
    Ba = np.vstack([b @ Df, Bf]) * scale
    Ca = np.hstack([C, d @ Cf])
    Da = d @ Df * scale
    P = scipy.linalg.solve_discrete_lyapunov(Aa, Ba @ Ba.T)
    var = np.einsum("ij,jk,ik->i", Ca, P, Ca) + np.sum(Da * Da, axis=1)
    return {k: math.sqrt(max(float(v), 0.0)) for k, v in zip(labels, var, strict=True)}


def one_minus_cosine_peaks(
    loop: ct.StateSpace,
    outputs,
    *,
    speed_m_s: float,
    gradient_m: float,
    gust_velocity_m_s: float,
    settle_s: float | None = None,
    surfaces=(),
) -> dict:
    """Peak outputs of a discrete loop in one "1-cos" gust (a linear simulation).

    The gust ``w_k = U/2 (1 - cos(pi V k dt / H))`` while ``V k dt <= 2 H`` (zero after),
    from rest; the run lasts ``2 H / V + settle_s``.

    Parameters
    ----------
    loop : control.StateSpace
        As :func:`turbulence_rms`.
    outputs : sequence of str
    speed_m_s, gradient_m, gust_velocity_m_s : float
        ``V`` [m/s], ``H`` [m], the peak ``U`` [m/s].
    settle_s : float, optional
        Time after the gust [s]; default five time constants of the loop's slowest pole
        (at most 20 s, at least 1 s).
    surfaces : sequence of str
        As :func:`turbulence_rms` (adds each surface's deflection and rate).

    Returns
    -------
    dict
        ``{output: max |y|}`` in the outputs' units (``inf`` where the loop is unstable).

    Examples
    --------
    A lag ``y' = (2 w - y) / T``, ``T = 0.2 s``, in a 1-cos gust of ``H = 50 m`` at 50 m/s
    (``2 H / V = 2 s``): the response nearly follows twice the gust's peak of 1 m/s:

    >>> import control as ct
    >>> loop = ct.ss(-5.0, 10.0, 1.0, 0.0, inputs=["gust_velocity_m_s"], outputs=["lift_N"])
    >>> peak = one_minus_cosine_peaks(ct.sample_system(loop, 0.002), ["lift_N"],
    ...     speed_m_s=50.0, gradient_m=50.0, gust_velocity_m_s=1.0)
    >>> round(peak["lift_N"], 3)
    1.846
    """
    A, b, C, d, dt, labels = _loop_matrices(loop, list(outputs), surfaces)
    speed = _positive("speed_m_s", speed_m_s)
    h = _positive("gradient_m", gradient_m)
    z = np.linalg.eigvals(A) if A.size else np.zeros(0)
    if z.size and np.max(np.abs(z)) >= 1.0:
        return dict.fromkeys(labels, math.inf)
    if settle_s is None:
        slowest = float(np.min(-np.log(np.maximum(np.abs(z), 1e-300)))) / dt if z.size else 1.0
        settle_s = min(max(5.0 / max(slowest, 1e-12), 1.0), 20.0)
    n_steps = int(math.ceil((2.0 * h / speed + float(settle_s)) / dt))
    s = speed * dt * np.arange(n_steps)
    w = np.where(s <= 2.0 * h, 0.5 * gust_velocity_m_s * (1.0 - np.cos(np.pi * s / h)), 0.0)
    x = np.zeros(A.shape[0])
    peak = np.zeros(C.shape[0])
    bw, dw = b[:, 0], d[:, 0]
    for wk in w:
        peak = np.maximum(peak, np.abs(C @ x + dw * wk))
        x = A @ x + bw * wk
    return {k: float(v) for k, v in zip(labels, peak, strict=True)}


# ------------------------------------------------------------------ the prediction


def _deg(x: float) -> float:
    return math.degrees(x) if math.isfinite(x) else x


def _reduction(closed: float, open_: float) -> float:
    if not (math.isfinite(closed) and math.isfinite(open_)) or open_ <= 0:
        return math.nan
    return 1.0 - closed / open_


@dataclasses.dataclass(frozen=True, eq=False)
class GustLoadPrediction:
    """The linear prediction of the CS 25.341 gust loads of one closed loop (module notes).

    Attributes
    ----------
    speed_m_s : float
        Speed of the loop [m/s].
    limits : dict
        ``{surface: {"max_deflection_deg", "max_rate_deg_s"}}``.
    gust_rows : tuple of dict
        Per 1-cos gradient: ``gradient_m``, ``gust_velocity_m_s`` (``U_ds``), the peak root
        bending moment open and closed loop (``open_peak_rbm_N_m``, ``closed_peak_rbm_N_m``),
        ``peak_rbm_reduction`` (1 - closed / open), the peak tip twist
        (``open_peak_tip_twist_deg``, ``closed_peak_tip_twist_deg``), per surface
        ``max_deflection_deg`` and ``max_rate_deg_s`` (dicts, closed loop).
    turbulence : dict
        ``speed_m_s``, ``sigma_m_s``, ``scale_m``, the RMS root bending moment and tip twist
        open and closed loop (``open_rms_rbm_N_m``, ..., ``closed_rms_tip_twist_deg``),
        ``rms_rbm_reduction``, ``tip_twist_rms_ratio``, ``rbm_rms_per_sigma`` (CS 25.341(b)'s
        ``A_bar``, closed loop) and ``cs25_limit_rbm_N_m`` (``U_sigma A_bar``), per surface
        ``rms_deflection_deg``, ``rms_rate_deg_s`` (at ``sigma``) and ``design_deflection_deg``,
        ``design_rate_deg_s`` (``U_sigma`` x the RMS per unit ``sigma``).
    worst_gradient_m : float
        The gradient of the largest closed-loop peak root bending moment [m].
    checks : tuple of dict
        ``name``, ``value``, ``required``, ``sense`` (``">="``/``"<="``), ``passed``: the
        spec's targets and limits (:class:`aeroservo.design.spec.GustLoadSpec`).
    spec : dict
        The :class:`~aeroservo.design.spec.GustLoadSpec` the checks used.
    saturation : dict
        Per surface ``deflection_demand_ratio`` and ``rate_demand_ratio``: the largest demand
        at the full design intensity (turbulence at ``U_sigma``, 1-cos at ``U_ds``) over the
        limit; above 1 the surface saturates there (reported, not a check unless
        ``surface_gust_fraction`` is 1).
    """

    speed_m_s: float
    limits: dict
    gust_rows: tuple
    turbulence: dict
    worst_gradient_m: float
    checks: tuple
    spec: dict
    saturation: dict = dataclasses.field(default_factory=dict)

    @property
    def failures(self) -> list[str]:
        """The checks not met, in words."""
        return [
            f"{c['name']}: {c['value']:.4g} (required {c['sense']} {c['required']:.4g})"
            for c in self.checks
            if not c["passed"]
        ]

    @property
    def passed(self) -> bool:
        return not self.failures

    def to_json(self) -> dict:
        """The prediction as JSON-ready data (``"source": "linear"``).

        Examples
        --------
        >>> p = GustLoadPrediction(65.0, {}, (), {}, 9.0, (), {})
        >>> p.to_json()["passed"], p.to_json()["source"]
        (True, 'linear')
        """
        return {
            "source": "linear",
            "passed": self.passed,
            "failures": self.failures,
            "speed_m_s": self.speed_m_s,
            "worst_gradient_m": self.worst_gradient_m,
            "limits": {k: dict(v) for k, v in self.limits.items()},
            "gust": [dict(r) for r in self.gust_rows],
            "turbulence": dict(self.turbulence),
            "checks": [dict(c) for c in self.checks],
            "spec": dict(self.spec),
            "saturation": {k: dict(v) for k, v in self.saturation.items()},
        }


def _gust_rows(closed, open_loop, speed, spec, names):
    rbm, twist = signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST
    rows = []
    for h in spec.gradients_m:
        u = design_gust_velocity_m_s(h, spec.reference_gust_velocity_m_s)
        kw = {"speed_m_s": speed, "gradient_m": float(h), "gust_velocity_m_s": u}
        o = one_minus_cosine_peaks(open_loop, [rbm, twist], **kw)
        c = one_minus_cosine_peaks(closed, [rbm, twist], surfaces=names, **kw)
        rows.append(
            {
                "gradient_m": float(h),
                "gust_velocity_m_s": u,
                "open_peak_rbm_N_m": o[rbm],
                "closed_peak_rbm_N_m": c[rbm],
                "peak_rbm_reduction": _reduction(c[rbm], o[rbm]),
                "open_peak_tip_twist_deg": _deg(o[twist]),
                "closed_peak_tip_twist_deg": _deg(c[twist]),
                "max_deflection_deg": {n: _deg(c[f"{n}_deflection_rad"]) for n in names},
                "max_rate_deg_s": {n: _deg(c[f"{n}_rate_rad_s"]) for n in names},
            }
        )
    return rows


def _turbulence_row(closed, open_loop, speed, spec, names, sigma):
    rbm, twist = signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST
    kw = {"speed_m_s": speed, "scale_m": spec.turbulence_scale_m, "sigma_m_s": sigma}
    o = turbulence_rms(open_loop, [rbm, twist], **kw)
    c = turbulence_rms(closed, [rbm, twist], surfaces=names, **kw)
    u_sigma = spec.turbulence_intensity_m_s
    ratio = c[twist] / o[twist] if o[twist] > 0 and math.isfinite(o[twist]) else math.nan
    return {
        "speed_m_s": speed,
        "sigma_m_s": sigma,
        "scale_m": spec.turbulence_scale_m,
        "open_rms_rbm_N_m": o[rbm],
        "closed_rms_rbm_N_m": c[rbm],
        "rms_rbm_reduction": _reduction(c[rbm], o[rbm]),
        "open_rms_tip_twist_deg": _deg(o[twist]),
        "closed_rms_tip_twist_deg": _deg(c[twist]),
        "tip_twist_rms_ratio": ratio,
        "rbm_rms_per_sigma": c[rbm] / sigma,
        "cs25_limit_rbm_N_m": c[rbm] / sigma * u_sigma,
        "rms_deflection_deg": {n: _deg(c[f"{n}_deflection_rad"]) for n in names},
        "rms_rate_deg_s": {n: _deg(c[f"{n}_rate_rad_s"]) for n in names},
        "design_deflection_deg": {
            n: _deg(c[f"{n}_deflection_rad"] / sigma * u_sigma) for n in names
        },
        "design_rate_deg_s": {n: _deg(c[f"{n}_rate_rad_s"] / sigma * u_sigma) for n in names},
    }


def _check(name, value, required, sense) -> dict:
    ok = value >= required if sense == ">=" else value <= required
    return {
        "name": name,
        "value": float(value),
        "required": float(required),
        "sense": sense,
        "passed": bool(math.isfinite(value) and ok),
    }


def _checks(rows, turb, worst, spec, limits) -> list:
    at = next(r for r in rows if r["gradient_m"] == worst)
    out = [
        _check(
            "RMS root bending moment reduction, turbulence",
            turb["rms_rbm_reduction"],
            spec.rms_rbm_reduction,
            ">=",
        ),
        _check(
            f"peak root bending moment reduction, worst 1-cos gradient (H = {worst:g} m)",
            at["peak_rbm_reduction"],
            spec.peak_rbm_reduction,
            ">=",
        ),
        _check(
            "RMS tip twist ratio, turbulence",
            turb["tip_twist_rms_ratio"],
            1.0 + spec.tip_twist_rms_rise,
            "<=",
        ),
    ]
    frac, g = spec.surface_limit_fraction, spec.surface_gust_fraction
    at = "" if g == 1.0 else f"{g:g} "
    for name, lim in limits.items():
        d, r = frac * lim["max_deflection_deg"], frac * lim["max_rate_deg_s"]
        out += [
            _check(
                f"{name} deflection at {at}U_sigma, turbulence [deg]",
                g * turb["design_deflection_deg"][name],
                d,
                "<=",
            ),
            _check(
                f"{name} rate at {at}U_sigma, turbulence [deg/s]",
                g * turb["design_rate_deg_s"][name],
                r,
                "<=",
            ),
            _check(
                f"{name} deflection, 1-cos gusts at {at}U_ds [deg]",
                g * max(x["max_deflection_deg"][name] for x in rows),
                d,
                "<=",
            ),
            _check(
                f"{name} rate, 1-cos gusts at {at}U_ds [deg/s]",
                g * max(x["max_rate_deg_s"][name] for x in rows),
                r,
                "<=",
            ),
        ]
    return out


def _saturation(rows, turb, limits) -> dict:
    """Per surface, the largest demand at the full design intensity over its limit
    (deflection and rate; turbulence at U_sigma, 1-cos at U_ds): > 1 saturates there."""
    out = {}
    for name, lim in limits.items():
        d = max(turb["design_deflection_deg"][name], *(x["max_deflection_deg"][name] for x in rows))
        r = max(turb["design_rate_deg_s"][name], *(x["max_rate_deg_s"][name] for x in rows))
        out[name] = {
            "deflection_demand_ratio": d / lim["max_deflection_deg"],
            "rate_demand_ratio": r / lim["max_rate_deg_s"],
        }
    return out


def predict_gust_loads(
    closed_loop: ct.StateSpace,
    open_loop: ct.StateSpace,
    *,
    speed_m_s: float,
    surface_limits: dict,
    spec=None,
    sigma_m_s: float = 1.0,
) -> GustLoadPrediction:
    """The linear prediction of the CS 25.341 gust loads and the spec's checks on them.

    Parameters
    ----------
    closed_loop : control.StateSpace
        Discrete closed loop, input ``gust_velocity_m_s``, outputs the root bending moment,
        the tip twist and the surfaces' deflections (``aeroservo.controllers.close_loop``,
        ``aeroservo.verify.surfaces.surface_closed_loop``).
    open_loop : control.StateSpace
        The same wing with the surfaces at rest: the wing model itself (its gust column) or
        an open loop with the gust input.
    speed_m_s : float
        Speed of both [m/s].
    surface_limits : dict
        ``{surface: (max deflection [rad], max rate [rad/s])}`` (as
        ``aeroservo.verify.surfaces.surface_limits``).
    spec : GustLoadSpec, optional
        Targets, limits, gradients, scale length (default: ``GustLoadSpec()``).
    sigma_m_s : float
        RMS gust velocity of the turbulence rows [m/s] (the march's default, 1 m/s; the
        design values scale with ``U_sigma``).

    Returns
    -------
    GustLoadPrediction

    Examples
    --------
    A toy wing at 60 m/s (2 modes, the thesis's sensors) under a velocity law:

    >>> import control as ct, numpy as np
    >>> from aeroservo.controllers import StaticOutputFeedback, close_loop
    >>> from aeroservo.design.spec import GustLoadSpec
    >>> wing = _toy_wing()
    >>> law = StaticOutputFeedback(["twist_rate_rad_s"], [[0.02]])
    >>> loop = close_loop(wing, law, speed_m_s=60.0)
    >>> p = predict_gust_loads(loop, wing, speed_m_s=60.0, surface_limits={"aileron":
    ...     (0.26, 3.5)}, spec=GustLoadSpec(gradients_m=[9.0, 107.0]))
    >>> [round(r["peak_rbm_reduction"], 3) for r in p.gust_rows]
    [0.0, -0.0]
    >>> round(p.turbulence["tip_twist_rms_ratio"], 3), p.passed
    (0.987, False)
    """
    from aeroservo.design.spec import GustLoadSpec

    spec = GustLoadSpec() if spec is None else spec
    speed = _positive("speed_m_s", speed_m_s)
    names = list(surface_limits)
    if not names:
        raise CaseError("surface_limits is empty: name each surface's (deflection, rate) limits")
    rows = _gust_rows(closed_loop, open_loop, speed, spec, names)
    turb = _turbulence_row(closed_loop, open_loop, speed, spec, names, float(sigma_m_s))
    worst = max(rows, key=lambda r: r["closed_peak_rbm_N_m"])["gradient_m"]
    limits = {
        k: {"max_deflection_deg": math.degrees(a), "max_rate_deg_s": math.degrees(b)}
        for k, (a, b) in surface_limits.items()
    }
    return GustLoadPrediction(
        speed_m_s=speed,
        limits=limits,
        gust_rows=tuple(rows),
        turbulence=turb,
        worst_gradient_m=float(worst),
        checks=tuple(_checks(rows, turb, worst, spec, limits)),
        spec=spec.model_dump(),
        saturation=_saturation(rows, turb, limits),
    )


def _toy_wing(speed_m_s: float = 60.0) -> ct.StateSpace:
    """A two-mode wing-section model for the examples (bending 5, torsion 20 rad/s)."""
    V = float(speed_m_s)
    K = np.array([[25.0, -0.02 * V], [0.0, 400.0]])
    Dm = np.array([[0.5, 0.0], [0.004 * V, 1.2 * (1.0 - V / 90.0)]])
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-K, -Dm]])
    B = np.array([[0, 0], [0, 0], [0.004 * V**2 / 100, 0.05 * V], [-0.03 * V**2 / 100, 0.02 * V]])
    C = np.array([[0, 0, 0, 1.0], [0, 1.0, 0, 0], [2000.0, 0, 0, 0]])
    cont = ct.ss(A, B, C, np.zeros((3, 2)))
    sampled = ct.sample_system(cont, 0.25 / V)
    return ct.ss(
        sampled.A,
        sampled.B,
        sampled.C,
        sampled.D,
        0.25 / V,
        inputs=[signals.AILERON_DEFLECTION, signals.GUST_VELOCITY],
        outputs=[signals.TWIST_RATE, signals.TIP_TWIST, signals.ROOT_BENDING_MOMENT],
    )


# ------------------------------------------------------------------ the synthesis's terms


def _is_casadi(*mats) -> bool:
    return any(type(m).__module__.startswith("casadi") for m in mats)


def _vech_maps(n: int):
    """The duplication ``(n^2, m)`` and elimination ``(m, n^2)`` matrices of a symmetric
    ``n x n`` matrix (column-major ``vec``, ``vech`` the lower triangle by columns)."""
    pairs = [(i, j) for j in range(n) for i in range(j, n)]
    m = len(pairs)
    rows_d, cols_d, rows_e, cols_e = [], [], [], []
    for k, (i, j) in enumerate(pairs):
        rows_d += [i + j * n] + ([j + i * n] if i != j else [])
        cols_d += [k] * (2 if i != j else 1)
        rows_e.append(k)
        cols_e.append(i + j * n)
    dup = ca.DM(ca.Sparsity.triplet(n * n, m, rows_d, cols_d), 1.0)
    elim = ca.DM(ca.Sparsity.triplet(m, n * n, rows_e, cols_e), 1.0)
    return dup, elim


def discrete_lyapunov_symbolic(A, Q):
    r"""``P`` with ``A P A^T - P + Q = 0`` (``Q`` symmetric), as a CasADi expression.

    The equation is linear in the ``m = n (n + 1) / 2`` entries of the symmetric ``P``:
    ``(I_m - E (A \otimes A) D) vech P = E vec Q`` with the elimination ``E`` and duplication
    ``D`` matrices, solved by CasADi's LU (MX: the ``lapacklu`` linear solver, whose
    derivatives CasADi knows, so IPOPT gets exact gradients and Hessians of the RMS); NumPy
    arrays go to :func:`scipy.linalg.solve_discrete_lyapunov`.

    Parameters
    ----------
    A : casadi.MX, casadi.SX, casadi.DM or ndarray, shape (n, n)
        Schur stable (the solution is the Gramian only then).
    Q : same kinds, shape (n, n)

    Returns
    -------
    P : same kind, shape (n, n)

    Examples
    --------
    >>> import casadi as ca, numpy as np
    >>> a = ca.MX.sym("a")
    >>> P = discrete_lyapunov_symbolic(ca.diag(ca.vertcat(a, 0.5)), ca.DM.eye(2))
    >>> f = ca.Function("f", [a], [P])
    >>> np.round(np.array(f(0.8)), 4).tolist()   # 1 / (1 - a^2), 1 / (1 - 0.25)
    [[2.7778, 0.0], [0.0, 1.3333]]
    """
    if not _is_casadi(A, Q):
        return scipy.linalg.solve_discrete_lyapunov(np.asarray(A, float), np.asarray(Q, float))
    n = int(A.shape[0])
    if isinstance(A, ca.DM) and isinstance(Q, ca.DM):
        return ca.DM(discrete_lyapunov_symbolic(np.array(A), np.array(Q)))
    dup, elim = _vech_maps(n)
    M = ca.DM.eye(dup.shape[1]) - ca.mtimes([elim, ca.kron(A, A), dup])
    rhs = ca.mtimes(elim, ca.vec(Q))
    p = ca.solve(M, rhs, "lapacklu", {}) if isinstance(M, ca.MX) else ca.solve(M, rhs)
    return ca.reshape(ca.mtimes(dup, p), n, n)


def _performance_rows(plant) -> dict:
    """The design plant's performance rows that the gust terms read (see
    :func:`gust_load_matrices`)."""
    names = list(plant.performance)
    missing = [n for n in (signals.ROOT_BENDING_MOMENT, signals.TIP_TWIST) if n not in names]
    if missing:
        raise CaseError(
            f"gust loads: the design plant's performance {names} lacks {missing}; allowed: a "
            "plant with both (the root bending moment through objective."
            "max_root_bending_moment_N_m)"
        )
    deflection = [i for i, n in enumerate(names) if n.endswith("_deflection_rad")]
    rate = [i for i, n in enumerate(names) if n.endswith("_rate_rad_s") and "twist" not in n]
    return {
        "rbm": names.index(signals.ROOT_BENDING_MOMENT),
        "twist": names.index(signals.TIP_TWIST),
        "deflection": deflection,
        "rate": rate,
    }


def gust_load_matrices(plant, scale_m: float = 762.0) -> tuple:
    """The design plant's matrices with the von Kármán filter in front of its gust column.

    Parameters
    ----------
    plant : aeroservo.design.plant.DesignPlant
        A white-gust plant (no Dryden filter) at a known speed, its performance holding the
        root bending moment and the tip twist (``performance_max`` with both; the surfaces'
        deflection and rate rows have their limits as Bryson scales).
    scale_m : float
        Scale length ``L`` [m].

    Returns
    -------
    tuple
        ``A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw`` as :meth:`DesignPlant.matrices`, with the
        filter's 3 states last and one disturbance input: unit-variance noise per sample
        that the filter turns into turbulence of ``sigma`` 1 m/s (the modal noise inputs of
        an LQG plant are dropped). :func:`aeroservo.design.closed_loop.closed_loop_matrices`
        closes it with any law.

    Examples
    --------
    >>> plant, _ = _toy_loop()   # a toy wing's design plant (root bending moment, tip twist)
    >>> A, Bu, Bw, *_ = gust_load_matrices(plant)
    >>> plant.system.nstates, A.shape, Bw.shape
    (5, (8, 8), (8, 1))
    """
    if plant.gust_filter is not None:
        raise CaseError(
            f"gust loads: the design plant's gust is shaped ({plant.gust_filter['kind']}); "
            "allowed: a white-gust plant (the von Kármán filter is added here)"
        )
    speed = float(plant.speed_m_s)
    if not (math.isfinite(speed) and speed > 0):
        raise CaseError(f"gust loads: the design plant's speed_m_s = {speed!r}: must be known")
    _performance_rows(plant)
    A, Bu, Bw, Cy, Dyu, Dyw, Cz, Dzu, Dzw = plant.matrices()
    dt = plant.dt_s
    f = von_karman_filter(scale_m, speed, dt)
    Af, Bf, Cf, Df = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (f.A, f.B, f.C, f.D))
    Bf, Df = Bf / math.sqrt(dt), Df / math.sqrt(dt)  # unit-variance samples of the noise
    g = 1.0 / plant.gust_scale  # the plant's gust column per m/s
    bg, dyg, dzg = Bw[:, :1] * g, Dyw[:, :1] * g, Dzw[:, :1] * g
    n, nf = A.shape[0], Af.shape[0]
    A2 = np.block([[A, bg @ Cf], [np.zeros((nf, n)), Af]])
    Bu2 = np.vstack([Bu, np.zeros((nf, Bu.shape[1]))])
    Bw2 = np.vstack([bg @ Df, Bf])
    return (
        A2,
        Bu2,
        Bw2,
        np.hstack([Cy, dyg @ Cf]),
        Dyu,
        dyg @ Df,
        np.hstack([Cz, dzg @ Cf]),
        Dzu,
        dzg @ Df,
    )


def _variances(A, B, C, D):
    """Per row of ``C``: ``C P C^T + D D^T`` with ``P`` the Gramian of ``(A, B)``."""
    P = discrete_lyapunov_symbolic(A, B @ B.T)
    if _is_casadi(A, B, C, D):
        return ca.diag(C @ P @ C.T) + ca.sum2(D * D)
    return np.einsum("ij,jk,ik->i", C, P, C) + np.sum(D * D, axis=1)


def _open_loop_variances(mats) -> np.ndarray:
    A, _, Bw, _, _, _, Cz, _, Dzw = mats
    if _radius(A) >= 1.0:
        raise CaseError(
            f"gust loads: the open loop is unstable (spectral radius {_radius(A):.6g}); "
            "allowed: design models in the gust band, below the open-loop flutter speed"
        )
    return _variances(A, Bw, Cz, Dzw)


def gust_load_objective(loop, plant, spec=None):
    """The gust-load term of the synthesis objective: the weighted squared ratio of the RMS
    root bending moment in von Kármán turbulence, closed / open loop.

    Parameters
    ----------
    loop : tuple
        ``A_cl, B_cl, C_cl, D_cl`` of the loop closed on :func:`gust_load_matrices`'s plant
        (:func:`aeroservo.design.closed_loop.closed_loop_matrices`; CasADi MX expressions
        of the law's parameters, or NumPy arrays).
    plant : DesignPlant
        The plant the matrices came from (its rows and Bryson scales).
    spec : GustLoadSpec, optional
        ``rms_rbm_weight`` and ``turbulence_scale_m`` (default ``GustLoadSpec()``).

    Returns
    -------
    casadi.MX or float
        ``rms_rbm_weight (RMS_cl / RMS_ol)^2``.

    Examples
    --------
    With no feedback the closed loop is the open loop: the ratio is 1.

    >>> plant, loop = _toy_loop()   # the toy wing's design plant, a zero gain
    >>> round(float(gust_load_objective(loop, plant)), 12)
    1.0
    """
    from aeroservo.design.spec import GustLoadSpec

    spec = GustLoadSpec() if spec is None else spec
    rows = _performance_rows(plant)
    ref = _open_loop_variances(gust_load_matrices(plant, spec.turbulence_scale_m))
    var = _variances(*loop)
    return spec.rms_rbm_weight * var[rows["rbm"]] / float(ref[rows["rbm"]])


@dataclasses.dataclass(frozen=True, eq=False)
class GustLoadConstraints:
    """Constraints ``g <= upper`` of :func:`gust_load_constraints`.

    Attributes
    ----------
    g : casadi.MX or ndarray, shape (n_g,)
    upper : ndarray, shape (n_g,)
    names : tuple of str
    """

    g: object
    upper: np.ndarray
    names: tuple

    def violations(self) -> dict:
        """``{name: g - upper}`` of a NumPy evaluation (> 0: violated).

        Examples
        --------
        >>> c = GustLoadConstraints(np.array([0.5, 1.2]), np.array([0.5625, 1.21]), ("a", "b"))
        >>> {k: round(v, 4) for k, v in c.violations().items()}
        {'a': -0.0625, 'b': -0.01}
        """
        g = np.asarray(self.g, dtype=float).ravel()
        return {n: float(v - u) for n, v, u in zip(self.names, g, self.upper, strict=True)}


def gust_load_constraints(loop, plant, spec=None) -> GustLoadConstraints:
    """The gust-load constraints of the synthesis, ``g <= upper`` (smooth: squared RMS).

    - ``(RMS_rbm,cl / RMS_rbm,ol)^2 <= (1 - rms_rbm_reduction)^2``;
    - ``(RMS_twist,cl / RMS_twist,ol)^2 <= (1 + tip_twist_rms_rise)^2``;
    - per surface deflection and rate row, ``(f U_sigma RMS / limit)^2 <=
      surface_limit_fraction^2`` (``RMS`` per unit ``sigma``, the limit its Bryson scale,
      ``f`` the spec's ``surface_gust_fraction``: the intensity the surface rows are judged at).

    The peak root bending moment in the 1-cos gusts is not among them (a peak over time is
    not smooth in the gains): :func:`predict_gust_loads` checks it on the result.

    Parameters
    ----------
    loop, plant, spec
        As :func:`gust_load_objective`.

    Returns
    -------
    GustLoadConstraints

    Examples
    --------
    No feedback: the ratios are 1, so the RMS reduction of 25 % is missed (``g - upper`` =
    ``1 - 0.75^2``) and the tip twist is within its rise:

    >>> plant, loop = _toy_loop()   # the toy wing's design plant, a zero gain
    >>> c = gust_load_constraints(loop, plant)
    >>> for name, excess in c.violations().items():
    ...     print(name, round(excess, 4))
    rms_rbm_ratio_squared 0.4375
    tip_twist_rms_ratio_squared -0.21
    aileron_deflection_rad_design_squared -1.0
    actuator_rate_rad_s_design_squared -1.0
    """
    from aeroservo.design.spec import GustLoadSpec

    spec = GustLoadSpec() if spec is None else spec
    rows = _performance_rows(plant)
    ref = _open_loop_variances(gust_load_matrices(plant, spec.turbulence_scale_m))
    var = _variances(*loop)
    u2 = (spec.surface_gust_fraction * spec.turbulence_intensity_m_s) ** 2
    parts = [
        var[rows["rbm"]] / float(ref[rows["rbm"]]),
        var[rows["twist"]] / float(ref[rows["twist"]]),
    ]
    upper = [(1.0 - spec.rms_rbm_reduction) ** 2, (1.0 + spec.tip_twist_rms_rise) ** 2]
    names = ["rms_rbm_ratio_squared", "tip_twist_rms_ratio_squared"]
    for i in (*rows["deflection"], *rows["rate"]):
        parts.append(u2 * var[i])
        upper.append(spec.surface_limit_fraction**2)
        names.append(f"{plant.performance[i]}_design_squared")
    g = ca.vertcat(*parts) if _is_casadi(*loop) else np.array([float(p) for p in parts])
    return GustLoadConstraints(g=g, upper=np.array(upper), names=tuple(names))


def _toy_loop():
    """The design plant of :func:`_toy_wing` (twist rate fed back, root bending moment and
    tip twist weighed) and its loop under a zero gain on :func:`gust_load_matrices`, for
    the examples."""
    from aeroservo.design.closed_loop import closed_loop_matrices
    from aeroservo.design.plant import design_plant

    plant = design_plant(
        _toy_wing(),
        [signals.TWIST_RATE],
        {signals.TIP_TWIST: 0.0175, signals.ROOT_BENDING_MOMENT: 500.0},
        max_deflection_rad=0.26,
        max_rate_rad_s=3.5,
        speed_m_s=60.0,
    )
    none = (np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.zeros((1, 1)))
    return plant, closed_loop_matrices(gust_load_matrices(plant), *none)


@dataclasses.dataclass(frozen=True, eq=False)
class GustLoadTerms:
    """The gust-load terms of a multi-model synthesis (:func:`gust_load_terms`).

    Attributes
    ----------
    objective : casadi.MX or float
        The mean over the models of :func:`gust_load_objective`.
    g : casadi.MX or ndarray, shape (n_g,)
        Every model's :func:`gust_load_constraints`, stacked.
    lower, upper : ndarray, shape (n_g,)
        ``-inf`` and the constraints' bounds: ``lower <= g <= upper``.
    names : tuple of str
        ``"<speed> m/s: <constraint>"`` per row.
    """

    objective: object
    g: object
    lower: np.ndarray
    upper: np.ndarray
    names: tuple


def gust_load_terms(plants, structure, theta, spec=None) -> GustLoadTerms:
    """The gust-load objective and constraints over the gust band's design plants.

    For each plant the law ``structure.discrete(theta, speed, dt)`` (an
    :class:`aeroservo.design.output_feedback.ControllerStructure`, or anything with that
    method) closes :func:`gust_load_matrices`'s plant
    (:func:`aeroservo.design.closed_loop.closed_loop_matrices`); the objective is the mean
    of :func:`gust_load_objective`, the constraints every model's
    :func:`gust_load_constraints`.

    Parameters
    ----------
    plants : sequence of DesignPlant
        The design plants of the gust band (each a white-gust plant weighing the root
        bending moment and the tip twist, its speed known).
    structure : ControllerStructure
    theta : casadi.MX or ndarray, shape (n_params,)
        The law's scaled parameters (symbolic for the NLP, numeric to evaluate).
    spec : GustLoadSpec, optional

    Returns
    -------
    GustLoadTerms

    Examples
    --------
    The toy wing's plant at one speed under a zero twist-rate gain, numerically and as a
    CasADi function of the gain:

    >>> import casadi as ca, numpy as np
    >>> from aeroservo.design.output_feedback import ControllerStructure
    >>> plant, _ = _toy_loop()
    >>> structure = ControllerStructure(plant.sensors, (0.05,))
    >>> terms = gust_load_terms([plant], structure, np.zeros(1))
    >>> round(float(terms.objective), 12), terms.names[1]
    (1.0, '60 m/s: tip_twist_rms_ratio_squared')
    >>> theta = ca.MX.sym("theta", 1)
    >>> symbolic = gust_load_terms([plant], structure, theta)
    >>> f = ca.Function("f", [theta], [symbolic.objective])
    >>> round(float(f(0.0)), 12)
    1.0
    """
    from aeroservo.design.closed_loop import closed_loop_matrices
    from aeroservo.design.spec import GustLoadSpec

    spec = GustLoadSpec() if spec is None else spec
    plants = list(plants)
    if not plants:
        raise CaseError("gust loads: no design plant in the gust band; give at least one")
    objective, parts, upper, names = 0.0, [], [], []
    for plant in plants:
        mats = gust_load_matrices(plant, spec.turbulence_scale_m)
        loop = closed_loop_matrices(mats, *structure.discrete(theta, plant.speed_m_s, plant.dt_s))
        objective = objective + gust_load_objective(loop, plant, spec)
        c = gust_load_constraints(loop, plant, spec)
        parts.append(c.g)
        upper.append(c.upper)
        names += [f"{plant.speed_m_s:g} m/s: {n}" for n in c.names]
    g = ca.vertcat(*parts) if _is_casadi(*parts) else np.concatenate(parts)
    up = np.concatenate(upper)
    return GustLoadTerms(objective / len(plants), g, np.full(up.shape, -np.inf), up, tuple(names))
