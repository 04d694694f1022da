"""The report's figures: one function per figure, each returning PNG bytes.

Drawn with matplotlib's object API on an Agg canvas (no pyplot, no global state), so the
functions are safe in worker processes and tests. Every axis label carries its unit.
"""

from __future__ import annotations

import io
import math

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from aeroservo.report.model import (
    ActuatorUsage,
    EnvelopeCurve,
    FlutterBranches,
    GustRMS,
    LoopResponse,
    MarginsVsSpeed,
    RootLocusData,
    VerificationRun,
    unit_of,
)

__all__ = [
    "actuator_figure",
    "envelope_figure",
    "flutter_figure",
    "gust_rms_figure",
    "loop_figure",
    "margins_figure",
    "png_size",
    "root_locus_figure",
    "time_history_figure",
]

WIDTH_IN = 10.0
DPI = 100
_PASS, _FAIL, _LIMIT = "#2e7d32", "#c62828", "#c62828"


def _figure(height_in: float, ncols: int = 1, nrows: int = 1, **kw):
    fig = Figure(figsize=(WIDTH_IN, height_in), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    for ax in axes.flat:
        ax.grid(True, color="0.88", linewidth=0.6)
        ax.set_axisbelow(True)
    return fig, axes


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    return buf.getvalue()


def png_size(data: bytes) -> tuple[int, int]:
    """Width and height [px] from a PNG's header (raises ValueError if not a PNG).

    Examples
    --------
    >>> from aeroservo.report.figures import png_size
    >>> png_size(b"\\x89PNG\\r\\n\\x1a\\n" + bytes(4) + b"IHDR" + (640).to_bytes(4, "big")
    ...          + (480).to_bytes(4, "big"))
    (640, 480)
    """
    if len(data) < 24 or data[:8] != b"\x89PNG\r\n\x1a\n" or data[12:16] != b"IHDR":
        raise ValueError("not a PNG image")
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def _colours(n: int):
    from matplotlib import colormaps

    cmap = colormaps["tab10"]
    return [cmap(i % 10) for i in range(n)]


def flutter_figure(
    open_loop: FlutterBranches | None, closed_loop: FlutterBranches | None = None
) -> bytes:
    """V-g and V-omega: damping ratio and frequency of each branch versus speed.

    Open loop dashed, closed loop solid, one colour per branch label; flutter speeds marked
    by vertical lines.

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.report.figures import flutter_figure, png_size
    >>> from aeroservo.report.model import FlutterBranches
    >>> speeds = np.array([60.0, 90.0, 120.0])
    >>> branches = FlutterBranches(speeds, np.array([[19.0], [19.2], [19.4]]),
    ...     np.array([[0.02], [0.0], [-0.02]]), ("torsion",), flutter_speed_m_s=90.0)
    >>> png_size(flutter_figure(branches))[0] > 0
    True
    """
    sweeps = [(b, ls) for b, ls in ((open_loop, "--"), (closed_loop, "-")) if b is not None]
    if not sweeps:
        raise ValueError("flutter_figure needs an open- or closed-loop sweep")
    labels = list(dict.fromkeys(lab for b, _ in sweeps for lab in b.branch_labels))
    colour = dict(zip(labels, _colours(len(labels)), strict=True))
    fig, axes = _figure(3.6, ncols=2, sharex=True)
    ax_g, ax_w = axes[0]
    for branches, ls in sweeps:
        name = branches.label or ("open loop" if ls == "--" else "closed loop")
        for j, lab in enumerate(branches.branch_labels):
            kw = dict(color=colour[lab], linestyle=ls, linewidth=1.2 if ls == "--" else 1.8)
            ax_g.plot(branches.speeds_m_s, branches.damping_ratio[:, j], **kw)
            ax_w.plot(branches.speeds_m_s, branches.frequencies_rad_s[:, j], **kw)
        if branches.flutter_speed_m_s is not None:
            for ax in (ax_g, ax_w):
                ax.axvline(branches.flutter_speed_m_s, color="0.3", linestyle=ls, linewidth=0.9)
            ax_g.annotate(
                f"{name} flutter\n{branches.flutter_speed_m_s:.1f} m/s",
                (branches.flutter_speed_m_s, 0.0),
                xycoords=("data", "axes fraction"),
                xytext=(3, 3),
                textcoords="offset points",
                va="bottom",
                fontsize=8,
                bbox=dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="0.8", alpha=0.9),
            )
    ax_g.axhline(0.0, color="black", linewidth=0.8)
    ax_g.set_xlabel("speed V [m/s]")
    ax_w.set_xlabel("speed V [m/s]")
    ax_g.set_ylabel("damping ratio ζ [1]  (g = 2ζ)")
    ax_w.set_ylabel("frequency ω [rad/s]")
    ax_g.set_title("V–g", fontsize=10)
    ax_w.set_title("V–ω", fontsize=10)
    handles = [ax_w.plot([], [], color=colour[lab], linewidth=1.8)[0] for lab in labels]
    names = list(labels)
    for branches, ls in sweeps:
        handles.append(ax_w.plot([], [], color="0.3", linestyle=ls)[0])
        names.append(branches.label or ("open loop" if ls == "--" else "closed loop"))
    fig.legend(handles, names, loc="outside right center", fontsize=8, frameon=False)
    return _png(fig)


def root_locus_figure(locus: RootLocusData) -> bytes:
    """Closed-loop eigenvalues as the gain scale runs, in the s-plane (upper half).

    Crosses: scale nearest 0 (open loop); dots: scale nearest 1 (the design).

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.report.figures import png_size, root_locus_figure
    >>> from aeroservo.report.model import RootLocusData
    >>> s = np.array([[-0.1 + 19j], [-0.5 + 19.5j], [-1.0 + 20j]])   # one branch, 3 scales
    >>> png_size(root_locus_figure(RootLocusData([0.0, 0.5, 1.0], s)))[0] > 0
    True
    """
    s = locus.s_plane()
    fig, axes = _figure(4.2)
    ax = axes[0, 0]
    upper = np.where(np.imag(s) >= -1e-9, s, np.nan + 0j)
    colours = _colours(s.shape[1])
    for j in range(s.shape[1]):
        label = locus.branch_labels[j] if locus.branch_labels else None
        ax.plot(upper[:, j].real, upper[:, j].imag, color=colours[j], linewidth=1.3, label=label)
    i0 = int(np.argmin(np.abs(locus.scales)))
    i1 = int(np.argmin(np.abs(locus.scales - 1.0)))
    open_note = " (open loop)" if locus.scales[i0] == 0 else ""
    for i, marker, size, note in ((i0, "x", 7, open_note), (i1, "o", 5, " (design)")):
        label = f"scale {locus.scales[i]:g}{note}"
        ax.plot(upper[i].real, upper[i].imag, marker, color="black", markersize=size, label=label)
    ax.axvline(0.0, color="black", linewidth=0.9)
    _clip_far_branches(ax, upper)
    ax.set_xlabel("real part σ [1/s]")
    ax.set_ylabel("imaginary part ω [rad/s]")
    where = f" at {locus.speed_m_s:g} m/s" if math.isfinite(locus.speed_m_s) else ""
    plane = f", discrete (dt = {locus.dt_s:.3g} s) mapped by ln z / dt" if locus.dt_s else ""
    ax.set_title(f"Root locus of the designed loop{where}{plane}", fontsize=10)
    fig.legend(loc="outside right center", fontsize=8, frameon=False)
    return _png(fig)


def _clip_far_branches(ax, s: np.ndarray) -> None:
    """Limit the axes to the branches near the imaginary axis: a branch whose decay rate
    is far beyond the oscillatory ones (an overdamped structural or lag pole) would squeeze
    the rest into a line; it is left out of view (its numbers stay in the data)."""
    finite = s[np.isfinite(s)]
    if finite.size == 0:
        return
    w = float(np.max(np.abs(finite.imag)))
    if w <= 0:
        return
    left = min(-0.05 * w, float(np.min(finite.real[finite.real >= -2.0 * w], initial=0.0)))
    right = max(0.15 * abs(left), float(np.max(finite.real)))
    pad = 0.05 * (right - left)
    ax.set_xlim(left - pad, right + pad)
    ax.set_ylim(-0.02 * w, 1.05 * w)


def margins_figure(margins: MarginsVsSpeed) -> bytes:
    """Gain margin, phase margin and disk margin versus speed, requirement lines dashed.

    Examples
    --------
    >>> from aeroservo.report.figures import margins_figure, png_size
    >>> from aeroservo.report.model import MarginsVsSpeed
    >>> margins = MarginsVsSpeed([60.0, 90.0], [9.0, 7.0], [60.0, 50.0], [0.6, 0.5])
    >>> png_size(margins_figure(margins))[0] > 0
    True
    """
    fig, axes = _figure(5.6, nrows=3, sharex=True)
    v = margins.speeds_m_s
    rows = [
        (
            margins.gain_margin_db,
            margins.disk_gain_margin_db,
            "gain margin [dB]",
            margins.required_gain_margin_db,
        ),
        (
            margins.phase_margin_deg,
            margins.disk_phase_margin_deg,
            "phase margin [deg]",
            margins.required_phase_margin_deg,
        ),
        (margins.disk_margin, None, "disk margin α [1]", None),
    ]
    multiloop = (
        margins.multiloop_disk_gain_margin_db,
        margins.multiloop_disk_phase_margin_deg,
        margins.multiloop_disk_margin,
    )
    for ax, ml in zip(axes[:, 0], multiloop, strict=True):
        if ml is not None:  # every sensor perturbed at once
            ax.plot(
                v,
                np.where(np.isfinite(ml), ml, np.nan),
                "^-.",
                color="#ef6c00",
                markersize=3.5,
                label="multiloop disk (sensors)",
            )
    for ax, (classical, disk, ylabel, required) in zip(axes[:, 0], rows, strict=True):
        finite = np.where(np.isfinite(classical), classical, np.nan)
        ax.plot(v, finite, "o-", color="#1565c0", markersize=4, label="classical")
        if disk is not None:
            ax.plot(
                v,
                np.where(np.isfinite(disk), disk, np.nan),
                "s--",
                color="#6a1b9a",
                markersize=3.5,
                label="disk",
            )
        if required is not None:
            ax.axhline(required, color=_LIMIT, linestyle=":", linewidth=1.2, label="required")
        ax.set_ylabel(ylabel)
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside right center", fontsize=8, frameon=False)
    axes[-1, 0].set_xlabel("speed V [m/s]")
    title = "Margins at the actuator input"
    if margins.multiloop_disk_margin is not None:
        title += "; multiloop disk margin at the sensors"
    axes[0, 0].set_title(title, fontsize=10)
    return _png(fig)


def time_history_figure(run: VerificationRun) -> bytes:
    """Linear prediction (dashed) over the nonlinear march (solid), one panel per signal.

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.report.figures import png_size, time_history_figure
    >>> from aeroservo.report.model import VerificationRun
    >>> t = np.linspace(0.0, 1.0, 50)
    >>> twist = {"tip_twist_rad": 0.01 * np.exp(-t) * np.sin(19 * t)}
    >>> run = VerificationRun("kick 90 m/s", 90.0, t, linear=twist, nonlinear=twist)
    >>> png_size(time_history_figure(run))[0] > 0
    True
    """
    names = run.signal_names
    fig, axes = _figure(1.0 + 1.45 * len(names), nrows=len(names), sharex=True)
    for ax, sig in zip(axes[:, 0], names, strict=True):
        if sig in run.nonlinear:
            ax.plot(
                run.time_s,
                run.nonlinear[sig],
                color="#1565c0",
                linewidth=1.4,
                label="nonlinear march",
            )
        if sig in run.linear:
            ax.plot(
                run.time_s,
                run.linear[sig],
                color="#e65100",
                linestyle="--",
                linewidth=1.1,
                label="linear model",
            )
        ax.set_ylabel(f"{sig}\n[{unit_of(sig, run.units)}]", fontsize=8)
    axes[0, 0].legend(loc="upper right", fontsize=8, ncols=2)
    axes[-1, 0].set_xlabel("time t [s]")
    axes[0, 0].set_title(f"{run.name}: linear vs nonlinear", fontsize=10)
    return _png(fig)


def gust_rms_figure(gust: GustRMS) -> bytes:
    """Closed-loop RMS as a percentage of open-loop RMS, per signal (100 % = no change).

    One bar per signal, green at or below 100 %, red above; a signal whose open-loop RMS
    is 0 has no ratio and says so.

    Examples
    --------
    >>> from aeroservo.report.figures import gust_rms_figure, png_size
    >>> from aeroservo.report.model import GustRMS
    >>> gust = GustRMS("von Karman", 74.0, ("root_bending_moment_N_m",), [900.0], [650.0])
    >>> png_size(gust_rms_figure(gust))[0] > 0
    True
    """
    ratio = (
        100.0 * gust.closed_loop_rms / np.where(gust.open_loop_rms == 0, np.nan, gust.open_loop_rms)
    )
    fig, axes = _figure(0.9 + 0.45 * len(gust.signals))
    ax = axes[0, 0]
    y = np.arange(len(gust.signals))
    colours = [_PASS if r <= 100.0 else _FAIL for r in np.nan_to_num(ratio, nan=100.0)]
    ax.barh(y, np.nan_to_num(ratio), color=colours, height=0.6)
    for yi, r in zip(y, ratio, strict=True):
        text = f" {r:.0f} %" if np.isfinite(r) else " undefined (open-loop RMS 0)"
        ax.text(r if np.isfinite(r) else 0.0, yi, text, va="center", fontsize=8)
    ax.axvline(100.0, color="black", linewidth=1.0)
    ax.set_yticks(y, [f"{s} [{unit_of(s, gust.units)}]" for s in gust.signals], fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, max(110.0, float(np.nanmax(ratio, initial=0.0)) * 1.15))
    ax.set_xlabel("closed-loop RMS / open-loop RMS [%]")
    ax.set_title(f"Gust response at {gust.speed_m_s:g} m/s: {gust.case}", fontsize=10)
    return _png(fig)


def actuator_figure(actuator: ActuatorUsage) -> bytes:
    """Peak deflection and rate per run as a percentage of their limits.

    Two panels (deflection, rate) of one bar per run, red past the limit's dotted line.

    Examples
    --------
    >>> from aeroservo.report.figures import actuator_figure, png_size
    >>> from aeroservo.report.model import ActuatorUsage
    >>> usage = ActuatorUsage(("kick 90 m/s",), [0.02], [0.3], 0.17, 1.7)
    >>> png_size(actuator_figure(usage))[0] > 0
    True
    """
    n = len(actuator.runs)
    fig, axes = _figure(1.1 + 0.42 * n, ncols=2, sharey=True)
    y = np.arange(n)
    limits = (
        (
            actuator.deflection_used(),
            f"limit {math.degrees(actuator.deflection_limit_rad):.3g} deg",
        ),
        (actuator.rate_used(), f"limit {math.degrees(actuator.rate_limit_rad_s):.3g} deg/s"),
    )
    for ax, (used, limit), what in zip(axes[0], limits, ("deflection", "rate"), strict=True):
        pct = 100.0 * used
        ax.barh(y, pct, color=[_PASS if p <= 100.0 else _FAIL for p in pct], height=0.6)
        ax.axvline(100.0, color=_LIMIT, linestyle=":", linewidth=1.2)
        ax.set_xlim(0, max(110.0, float(np.max(pct, initial=0.0)) * 1.15))
        ax.set_xlabel(f"peak {what} [% of limit]")
        ax.set_title(f"aileron {what} ({limit})", fontsize=10)
    axes[0, 0].set_yticks(y, list(actuator.runs), fontsize=8)
    axes[0, 0].invert_yaxis()
    return _png(fig)


def envelope_figure(curve: EnvelopeCurve) -> bytes:
    """The every-mode minimum damping ratio versus speed, the requirement dotted, design
    points and band edges marked, the absolute and robust flutter speeds drawn.

    Examples
    --------
    >>> from aeroservo.report.figures import envelope_figure, png_size
    >>> from aeroservo.report.model import EnvelopeCurve
    >>> curve = EnvelopeCurve([60.0, 90.0, 120.0], [0.05, 0.03, -0.01], 0.015, [60.0], [100.0],
    ...                       110.0, 95.0)
    >>> png_size(envelope_figure(curve))[0] > 0
    True
    """
    fig, axes = _figure(3.6)
    ax = axes[0, 0]
    v, zeta = curve.speeds_m_s, curve.min_damping_ratio
    ax.plot(v, zeta, ".-", color="#1565c0", markersize=4, label="minimum damping (every mode)")
    if curve.required_damping_ratio is not None:
        ax.axhline(curve.required_damping_ratio, color=_LIMIT, linestyle=":", label="required")
    ax.axhline(0.0, color="0.4", linewidth=0.8)
    for k, d in enumerate(curve.design_speeds_m_s):
        ax.axvline(
            d,
            color="#2e7d32",
            linestyle="--",
            linewidth=0.8,
            label="design point" if k == 0 else None,
        )
    for k, e in enumerate(curve.band_edges_m_s):
        ax.axvline(
            e, color="#6a1b9a", linestyle="-.", linewidth=1.0, label="band edge" if k == 0 else None
        )
    for speed, name, colour in (
        (curve.absolute_flutter_speed_m_s, "absolute flutter", _FAIL),
        (curve.robust_flutter_speed_m_s, "robust flutter", "#ef6c00"),
    ):
        if speed is not None:
            ax.axvline(speed, color=colour, linewidth=1.6, label=f"{name} {speed:.1f} m/s")
    ax.set_xlabel("speed V [m/s]")
    ax.set_ylabel("minimum damping ratio ζ [1]")
    ax.set_title("Envelope: full-order closed loops", fontsize=10)
    fig.legend(loc="outside right center", fontsize=8, frameon=False)
    return _png(fig)


def _disk_circle(alpha: float):
    """The balanced disk's circle in the Nyquist plane (real-axis ends -(2 +- a)/(2 -+ a))."""
    if not (alpha is not None and 0 < alpha < 2):
        return None
    x1, x2 = -(2 + alpha) / (2 - alpha), -(2 - alpha) / (2 + alpha)
    t = np.linspace(0, 2 * math.pi, 200)
    c, r = 0.5 * (x1 + x2), 0.5 * abs(x1 - x2)
    return c + r * np.cos(t), r * np.sin(t)


def loop_figure(loop: LoopResponse) -> bytes:
    """The loop at the actuator: Bode (magnitude, phase), Nyquist with the critical point and
    the balanced disk, Nichols with the margin exclusion zone around (-180 deg, 0 dB).

    Examples
    --------
    >>> import numpy as np
    >>> from aeroservo.report.figures import loop_figure, png_size
    >>> from aeroservo.report.model import LoopResponse
    >>> w = np.logspace(-1, 2, 50)
    >>> L = 2.0 / (1j * w / 10 + 1) ** 3
    >>> png_size(loop_figure(LoopResponse(100.0, w, L.real, L.imag, 0.8, 6.0, 45.0)))[0] > 0
    True
    """
    fig, axes = _figure(7.0, ncols=2, nrows=2)
    w = loop.omega_rad_s
    L = loop.loop_real + 1j * loop.loop_imag
    keep = w > 0
    with np.errstate(divide="ignore"):
        mag_db = 20 * np.log10(np.abs(L))
    phase = np.degrees(np.unwrap(np.angle(L)))
    phase -= 360.0 * np.ceil((phase[keep][0] if keep.any() else 0.0) / 360.0)
    ax = axes[0, 0]
    ax.semilogx(w[keep], mag_db[keep], color="#1565c0")
    ax.axhline(0.0, color="0.4", linewidth=0.8)
    ax.set_ylabel("|L| [dB]")
    ax.set_title(f"Bode, loop at the actuator, {loop.speed_m_s:.1f} m/s", fontsize=10)
    ax = axes[1, 0]
    ax.semilogx(w[keep], phase[keep], color="#1565c0")
    ax.set_xlabel("frequency ω [rad/s]")
    ax.set_ylabel("arg L [deg]")
    ax = axes[0, 1]
    ax.plot(L.real, L.imag, color="#1565c0", label="L(e^{jωΔt})")
    ax.plot(L.real, -L.imag, color="#1565c0", alpha=0.35, linewidth=0.8)
    ax.plot([-1.0], [0.0], "x", color=_FAIL, markersize=9, label="critical point -1")
    circle = _disk_circle(loop.disk_margin)
    if circle is not None:
        ax.plot(*circle, color="#6a1b9a", linestyle="--", label=f"disk α = {loop.disk_margin:.3g}")
    span = max(2.5, min(10.0, float(np.nanmax(np.abs(L))) * 1.05))
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re L [1]")
    ax.set_ylabel("Im L [1]")
    ax.set_title("Nyquist", fontsize=10)
    ax.legend(fontsize=7, frameon=False, loc="upper right")
    ax = axes[1, 1]
    ax.plot(phase[keep], mag_db[keep], color="#1565c0")
    gm, pm = loop.required_gain_margin_db, loop.required_phase_margin_deg
    for centre in sorted({-180.0 + 360.0 * k for k in range(-3, 2)}):
        if gm is not None and pm is not None:
            ax.fill(
                [centre - pm, centre + pm, centre + pm, centre - pm],
                [-gm, -gm, gm, gm],
                color=_FAIL,
                alpha=0.15,
                linewidth=0,
            )
        ax.plot([centre], [0.0], "x", color=_FAIL)
    finite = phase[keep][np.isfinite(mag_db[keep])]
    if finite.size:
        ax.set_xlim(min(-360.0, finite.min() - 10), max(0.0, finite.max() + 10))
    ax.set_ylim(-40.0, 40.0)
    ax.set_xlabel("arg L [deg]")
    ax.set_ylabel("|L| [dB]")
    ax.set_title("Nichols, margin exclusion zone shaded", fontsize=10)
    return _png(fig)
