"""V-g and V-omega plots of flutter sweeps (matplotlib, imported when a plot is drawn)."""

from __future__ import annotations

from pathlib import Path

from aeroservo.aeroelastic.flutter import FlutterResult
from aeroservo.errors import CaseError

__all__ = ["plot_flutter"]


def plot_flutter(results, out_dir, *, stem: str = "flutter") -> list:
    """V-g and V-omega plots (PNG) of one or more :class:`FlutterResult` in ``out_dir``.

    Returns
    -------
    list of pathlib.Path
        ``{stem}_vg.png`` and ``{stem}_vomega.png``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if isinstance(results, FlutterResult):
        results = [results]
    out = Path(out_dir)
    if not out.is_dir():
        raise CaseError(f"out_dir = {str(out)!r} is not an existing folder")
    paths = []
    for kind in ("vg", "vomega"):
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for r, style in zip(results, ("-", "--", ":", "-."), strict=False):
            values = r.damping_ratio if kind == "vg" else r.frequencies_rad_s
            for b in range(values.shape[1]):
                ax.plot(
                    r.speeds_m_s,
                    values[:, b],
                    style,
                    marker=".",
                    lw=1,
                    label=f"{r.method} {r.branch_labels[b]}" if b < 8 else None,
                )
            if kind == "vg" and r.flutter_speed_m_s is not None:
                ax.axvline(r.flutter_speed_m_s, color="k", ls=style, lw=0.8)
        ax.set_xlabel("speed [m/s]")
        if kind == "vg":
            ax.axhline(0.0, color="grey", lw=0.5)
            ax.set_ylabel("damping ratio [-]")
            ax.set_ylim(-0.1, 0.3)
        else:
            ax.set_ylabel("frequency [rad/s]")
            ax.set_ylim(0, 130)
        ax.legend(fontsize=6, ncol=2)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        path = out / f"{stem}_{kind}.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)
    return paths
