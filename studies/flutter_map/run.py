"""Flutter map of the thesis wing over CG offset x elastic-axis position (a dask sweep).

Two sweeps of :func:`aeroservo.sweeps.run_sweep` over the same grid — the section CG offset
aft of the elastic axis, ``sections.cg_offset_m``, and the elastic axis's chordwise position,
``geometry.elastic_axis_chord_frac`` — one with strip-theory p-k on the full modal model
(4 bending + 3 torsion modes), one with the linearised UVLM on a coarse lattice (8 strips x 2
chordwise panels, 4-chord wake; the default 16 x 4 lattice costs ~4x more per point, too
much for a 2-core machine shared with other jobs). Writes into ``studies/flutter_map/out/``:

* ``flutter_speed_map.png`` — flutter-speed contours, p-k beside UVLM;
* ``flutter_frequency_map.png`` — flutter-frequency contours, p-k beside UVLM;
* ``divergence_map.png`` — p-k divergence speed (the lattice sweep finds none in its range);
* ``cg_trend.png`` — flutter speed against CG offset for each elastic-axis position;
* ``results.json`` — the maps as nested lists, the checks of the classic trends, timings;
* ``flutter_map_pk.nc``, ``flutter_map_uvlm.nc`` — the sweep datasets (not committed).

    .venv/bin/python studies/flutter_map/run.py [--workers N] [--quick] [--resume]

``--quick``: a 3 x 3 grid. Finished points are kept in ``out/*.nc.parts/``; ``--resume``
continues an interrupted run.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import shutil  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

OUT = Path(__file__).resolve().parent / "out"
CG = "sections.cg_offset_m"
EA = "geometry.elastic_axis_chord_frac"
COARSE_UVLM = [
    "discretisation.n_span=8",
    "discretisation.n_chord=2",
    "discretisation.wake_length_chords=4",
]


def _grids(quick: bool) -> list[str]:
    if quick:
        return [f"{CG}=-0.05:0.15:0.1", f"{EA}=0.25,0.305,0.35"]
    return [f"{CG}=-0.05:0.15:0.05", f"{EA}=0.25,0.28,0.305,0.33,0.35"]


def _sweep(name, analysis, overrides, grid, executor, resume):
    from aeroservo.sweeps import parts_dir, run_sweep

    out = OUT / f"flutter_map_{name}.nc"
    if not resume:
        shutil.rmtree(parts_dir(out), ignore_errors=True)

    def progress(done, total):
        print(f"\r{name}: {done}/{total} points", end="", flush=True)

    result = run_sweep(
        "luton1991",
        grid,
        analysis,
        overrides=overrides,
        out=out,
        executor=executor,
        resume=resume,
        progress=progress,
    )
    print(
        f"\r{name}: {result.n_points} points, {result.n_failed} failed, "
        f"{result.n_reused} reused, {result.seconds:.0f} s ({result.executor})"
    )
    return result


def _contour(ax, ds, name, label, levels=12):
    cg = ds[CG].values * 100.0
    ea = ds[EA].values * 100.0
    z = ds[name].values.T  # rows: elastic axis, columns: CG offset
    if np.isfinite(z).sum() >= 4:
        filled = ax.contourf(cg, ea, np.ma.masked_invalid(z), levels=levels, cmap="viridis")
        lines = ax.contour(
            cg, ea, np.ma.masked_invalid(z), levels=filled.levels, colors="k", linewidths=0.5
        )
        ax.clabel(lines, fmt="%.0f", fontsize=7)
        ax.figure.colorbar(filled, ax=ax, label=label)
    xx, yy = np.meshgrid(cg, ea)
    ax.plot(xx[~np.isfinite(z)], yy[~np.isfinite(z)], "rx", ms=5, label="none in range")
    ax.set_xlabel("CG aft of elastic axis [% chord]")
    ax.set_ylabel("elastic axis [% chord from LE]")


def _figures(pk, uvlm) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    for name, label, stem in (
        ("flutter_speed_m_s", "flutter speed [m/s]", "flutter_speed_map"),
        ("flutter_frequency_rad_s", "flutter frequency [rad/s]", "flutter_frequency_map"),
    ):
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
        for ax, ds, title in (
            (axes[0], pk, "strip-theory p-k (4+3 modes)"),
            (axes[1], uvlm, "linear UVLM, 8x2 lattice, 1.2 deg"),
        ):
            _contour(ax, ds, name, label)
            ax.set_title(title)
        fig.suptitle(f"luton1991: {label}")
        fig.savefig(OUT / f"{stem}.png", dpi=120)
        plt.close(fig)
        paths.append(str(OUT / f"{stem}.png"))
    fig, ax = plt.subplots(figsize=(5.5, 4.2), constrained_layout=True)
    _contour(ax, pk, "divergence_speed_m_s", "divergence speed [m/s]")
    ax.set_title("p-k static divergence speed")
    fig.savefig(OUT / "divergence_map.png", dpi=120)
    plt.close(fig)
    paths.append(str(OUT / "divergence_map.png"))
    fig, ax = plt.subplots(figsize=(6.5, 4.5), constrained_layout=True)
    colours = plt.cm.plasma(np.linspace(0, 0.85, pk.sizes[EA]))
    for j, ea in enumerate(pk[EA].values):
        cg = pk[CG].values * 100
        ax.plot(
            cg,
            pk["flutter_speed_m_s"].values[:, j],
            "-o",
            color=colours[j],
            label=f"EA {100 * ea:.1f} % p-k",
        )
        ax.plot(
            cg,
            uvlm["flutter_speed_m_s"].values[:, j],
            "--s",
            color=colours[j],
            mfc="none",
            label=f"EA {100 * ea:.1f} % UVLM",
        )
    ax.set_xlabel("CG aft of elastic axis [% chord]")
    ax.set_ylabel("flutter speed [m/s]")
    ax.set_title("flutter speed falls as the CG moves aft")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.savefig(OUT / "cg_trend.png", dpi=120)
    plt.close(fig)
    paths.append(str(OUT / "cg_trend.png"))
    return paths


def _trend(ds) -> dict:
    """Where the classic trends hold: flutter speed falls with the CG aft (along CG, per EA
    position) and with the elastic axis aft (along EA, per CG offset)."""
    v = ds["flutter_speed_m_s"].values
    along_cg = np.diff(v, axis=0)
    along_ea = np.diff(v, axis=1)
    return {
        "falls_with_cg_aft": int(np.sum(along_cg < 0)),
        "rises_with_cg_aft": int(np.sum(along_cg >= 0)),
        "falls_with_ea_aft": int(np.sum(along_ea < 0)),
        "rises_with_ea_aft": int(np.sum(along_ea >= 0)),
    }


def _plain(ds, name):
    return [
        [None if not math.isfinite(x) else round(float(x), 3) for x in row]
        for row in ds[name].values
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=None, help="local workers (0: serial)")
    parser.add_argument("--quick", action="store_true", help="3 x 3 grid")
    parser.add_argument("--resume", action="store_true", help="reuse finished points")
    args = parser.parse_args()

    from aeroservo.sweeps import ExecutorOptions, FlutterAnalysis

    OUT.mkdir(exist_ok=True)
    grid = _grids(args.quick)
    executor = ExecutorOptions(workers=args.workers)
    t0 = time.perf_counter()
    pk_analysis = FlutterAnalysis(speeds_m_s=tuple(range(20, 301, 10)), method="pk")
    pk = _sweep("pk", pk_analysis, [], grid, executor, args.resume)
    uvlm_analysis = FlutterAnalysis(
        speeds_m_s=tuple(float(v) for v in range(30, 151, 10)),
        method="uvlm",
        alpha_rad=math.radians(1.2),
        speed_tol_m_s=0.5,
    )
    uvlm = _sweep("uvlm", uvlm_analysis, COARSE_UVLM, grid, executor, args.resume)
    figures = _figures(pk.dataset, uvlm.dataset)
    results = {
        "grid": grid,
        "cg_offset_m": pk.dataset[CG].values.tolist(),
        "elastic_axis_chord_frac": pk.dataset[EA].values.tolist(),
        "rows": "CG offset (outer), elastic axis (inner)",
        "pk": {
            "flutter_speed_m_s": _plain(pk.dataset, "flutter_speed_m_s"),
            "flutter_frequency_rad_s": _plain(pk.dataset, "flutter_frequency_rad_s"),
            "divergence_speed_m_s": _plain(pk.dataset, "divergence_speed_m_s"),
            "trend": _trend(pk.dataset),
            "seconds": pk.seconds,
            "n_failed": pk.n_failed,
        },
        "uvlm_coarse_1p2deg": {
            "lattice": COARSE_UVLM,
            "flutter_speed_m_s": _plain(uvlm.dataset, "flutter_speed_m_s"),
            "flutter_frequency_rad_s": _plain(uvlm.dataset, "flutter_frequency_rad_s"),
            "divergence_speed_m_s": _plain(uvlm.dataset, "divergence_speed_m_s"),
            "trend": _trend(uvlm.dataset),
            "seconds": uvlm.seconds,
            "n_failed": uvlm.n_failed,
        },
        "executor": pk.executor,
        "load_average_1min": os.getloadavg()[0],
        "total_s": time.perf_counter() - t0,
        "figures": figures,
    }
    (OUT / "results.json").write_text(json.dumps(results, indent=1))
    print(json.dumps({k: results[k] for k in ("total_s", "executor")}))
    print(
        "p-k trend:", results["pk"]["trend"], " UVLM trend:", results["uvlm_coarse_1p2deg"]["trend"]
    )


if __name__ == "__main__":
    main()
