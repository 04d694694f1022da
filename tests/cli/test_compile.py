"""``aeroservo compile`` and the first run's notice (issue 24 item 7).

The kernel tables (:mod:`aeroservo.kernels`, which the command calls) are checked against
what numba itself records: after the public functions run on small inputs, each kernel's
dispatcher holds exactly the signatures its module's ``KERNELS`` lists (so ``aeroservo
compile`` compiles what the library calls, and no extra variant). The notice is checked in
fresh processes, where the listener is installed by importing numba after
:func:`announce_first_compile`.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numba.core.dispatcher import Dispatcher

from aeroservo.aero import biot_savart, wake_far_field
from aeroservo.cli import main
from aeroservo.cli.compile_cmd import FIRST_COMPILE_NOTICE
from aeroservo.kernels import compile_kernels, kernel_table
from aeroservo.lti import frequency

ROOT = Path(__file__).resolve().parents[2]


def _exercise_public_functions() -> None:
    """Every path of the public functions to the cached kernels, on small inputs."""
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(6, 3))
    soup = biot_savart.SegmentSoup(rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), np.ones(5))
    grid = biot_savart.VortexGrid(rng.normal(size=(3, 4, 3)), np.ones((2, 4)), np.ones((3, 3)))
    lattice = biot_savart.LatticeSoup(
        rng.normal(size=(1, 3)), rng.normal(size=(1, 3)), np.ones(1), (grid,)
    )
    # above PARALLEL_MIN_PAIRS: the parallel kernels
    many = rng.normal(size=(biot_savart.PARALLEL_MIN_PAIRS // soup.n_segments + 1, 3))
    for where in (pts, many):
        biot_savart.induced_velocity(where, soup)
    big = biot_savart.VortexGrid(rng.normal(size=(41, 41, 3)), np.ones((40, 41)), np.ones((41, 40)))
    n_big = 2 * 40 * 41  # its segments (the pair count that picks the kernel)
    big_lattice = biot_savart.LatticeSoup(
        np.zeros((n_big, 3)), np.zeros((n_big, 3)), np.zeros(n_big), (big,)
    )
    biot_savart.induced_velocity(pts, lattice, symmetric=True)
    n_points = biot_savart.PARALLEL_MIN_PAIRS // n_big + 1
    biot_savart.induced_velocity(rng.normal(size=(n_points, 3)), big_lattice)
    biot_savart.normal_influence(pts, pts, soup, "smooth", 0.1)
    biot_savart.segment_velocity_dense(pts, soup)
    biot_savart.adjoint_normal_influence(pts, rng.normal(size=(2, 6, 3)), soup)
    r = np.arange(9)[:, None] * 0.1 + 0 * np.arange(6)[None, :]
    k = 0 * np.arange(9)[:, None] + 0.2 * np.arange(6)[None, :]
    verts = np.stack([r, k, 0.0 * r], axis=-1)
    far = wake_far_field.FarField(opening_angle=0.5, leaf_rings=4)
    wake_far_field.wake_velocity(np.array([[3.0, 1.0, 0.5]]), verts, np.ones((8, 5)), far)
    # the library's wakes are frozen (read-only) arrays: the same signatures
    frozen_verts, frozen_gam = verts.copy(), np.ones((8, 5))
    frozen_verts.flags.writeable = frozen_gam.flags.writeable = False
    wake_far_field.wake_velocity(np.array([[3.0, 1.0, 0.5]]), frozen_verts, frozen_gam, far)
    frozen_pts = pts.copy()
    frozen_pts.flags.writeable = False
    biot_savart.induced_velocity(frozen_pts, soup)
    biot_savart.induced_velocity(frozen_pts, lattice, symmetric=True)
    resp = frequency.SchurResponse(np.diag([0.5, 0.2]), np.ones((2, 1)), np.ones((1, 2)), 0, 0.1)
    resp(np.array([0.0, 1.0]))


def _check_tables() -> None:
    _exercise_public_functions()
    rows = kernel_table()
    assert len(rows) == sum(len(m.KERNELS) for m in (biot_savart, wake_far_field, frequency)), (
        "a kernel module is missing from KERNEL_MODULES"
    )
    for name, dispatcher, signatures in rows:
        used = set(dispatcher.signatures)
        listed = {tuple(s) for s in signatures}
        assert used == listed, f"{name}: the library called {used}, the table lists {listed}"


@pytest.mark.slow
def test_the_kernel_tables_are_the_signatures_the_library_calls():
    # in a fresh interpreter: other tests call kernels directly with arrays of their own
    # (layouts, read-only views), which adds signatures to the process's dispatchers that no
    # library path asks for; only the public functions' own calls may be in the table
    code = (
        "import runpy; "
        f"runpy.run_path({str(Path(__file__).resolve())!r}, run_name='tables')['_check_tables']()"
    )
    try:
        _fresh_process(code)
    except subprocess.CalledProcessError as failed:
        pytest.fail(failed.stderr.strip().splitlines()[-1])


def test_the_kernel_tables_examples_run():
    import doctest

    import aeroservo.kernels

    result = doctest.testmod(aeroservo.kernels)
    assert result.failed == 0 and result.attempted > 0


def test_every_cached_kernel_of_the_modules_is_in_a_table():
    """A new ``cache=True`` entry point called from Python must be compiled ahead too."""
    tabled = {id(d) for _, d, _ in kernel_table()}
    # kernels called only from other kernels (compiled and cached with their callers)
    inner = {"_point_velocity", "_grid_points", "_add_segment_moments"}
    for module in (biot_savart, wake_far_field, frequency):
        for name, obj in vars(module).items():
            if not isinstance(obj, Dispatcher) or obj.stats.cache_path is None or name in inner:
                continue  # not a numba function, or one compiled with its caller only
            assert id(obj) in tabled, f"{module.__name__}.{name} is cached but not in KERNELS"


@pytest.mark.slow  # fresh processes that compile or load every kernel (5-16 s each)
def test_compile_command_names_every_kernel_and_loads_them(capsys):
    assert main(["compile", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [row["name"] for row in out["kernels"]] == [name for name, _, _ in kernel_table()]
    # a second time in the same process: every kernel is already there, nothing compiles
    assert not any(row["compiled"] for row in compile_kernels())
    for _, dispatcher, signatures in kernel_table():
        assert {tuple(s) for s in signatures} <= set(dispatcher.signatures)


def _fresh_process(code: str, cache_dir: Path | None = None) -> subprocess.CompletedProcess:
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True, check=True
    )


_PROBE = (
    "import sys\n"
    "from aeroservo.cli.compile_cmd import announce_first_compile\n"
    "announce_first_compile(sys.argv[1:])\n"
    "import numba\n"
    "def probe(x):\n"
    "    return x + 1\n"
    "probe.__module__ = 'aeroservo.probe'  # an aeroservo kernel, compiled now\n"
    "assert numba.njit(probe)(1) == 2\n"
    "assert numba.njit(probe)(2.0) == 3.0\n"
)


@pytest.mark.slow  # fresh processes that compile or load every kernel (5-16 s each)
def test_a_compile_prints_one_line_once_and_nothing_under_json():
    shown = _fresh_process(_PROBE.replace("sys.argv[1:]", "['linearize', 'luton1991']"))
    assert shown.stderr.splitlines() == [FIRST_COMPILE_NOTICE]
    for argv in ("['linearize', '--json']", "['compile']"):
        quiet = _fresh_process(_PROBE.replace("sys.argv[1:]", argv))
        assert quiet.stderr == "", argv


@pytest.mark.slow  # fresh processes that compile or load every kernel (5-16 s each)
def test_a_warm_cache_prints_nothing(tmp_path):
    code = (
        "import numpy as np\n"
        "from aeroservo.cli.compile_cmd import announce_first_compile\n"
        "announce_first_compile(['aero'])\n"
        "from aeroservo.aero.biot_savart import SegmentSoup, induced_velocity\n"
        "soup = SegmentSoup(np.zeros((1, 3)), np.ones((1, 3)), np.ones(1))\n"
        "induced_velocity(np.array([[0.0, 1.0, 0.0]]), soup)\n"
    )
    cold = _fresh_process(code, tmp_path)  # compiles the serial kernel into the empty cache
    assert cold.stderr.splitlines() == [FIRST_COMPILE_NOTICE]
    warm = _fresh_process(code, tmp_path)
    assert warm.stderr == ""
