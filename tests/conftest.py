"""Shared, session-scoped coarse objects of the thesis wing (luton1991).

The physics is the preset's; only the mesh (and, where said, the modes) is coarser, so that
marches and linearisations take seconds. Each fixture is built once per test session and is
read-only by convention (the case is frozen; do not modify the model's matrices).

- ``coarse_overrides``: the 8 x 2 lattice (``n_span = 8``, ``n_chord = 2``, the thesis's shed
  placement) as ``--set``-able ``dotted.key=value`` strings; ``coarse_overrides_3`` the 8 x 3
  lattice (default placement);
- ``coarse_case``, ``coarse_case_3``: the cases of those lattices;
- ``coarse_model_100``: ``(case, LinearModel)`` of the 8 x 2 case at 100 m/s, 1.2 deg (thesis
  5.3's pair, just above flutter), shared by the root-locus and identification tests.

- ``demo_run``: one ``aeroservo demo`` run per session (0.4 s marches), shared by the tests
  of ``tests/cli/test_demo.py`` that read what it printed and wrote.

- ``chromium``: the headless Chromium of the browser tests (the report as a reader sees it).

Without a Chromium on PATH a test that needs one skips, with the install hint of
``find_chromium`` as its reason in pytest's summary: through the ``chromium`` fixture, or
when the test raises ``ChromiumNotFoundError`` itself (``write_report(..., screenshot=True)``).
Under ``CI=true`` (``.ci/run``) these tests never skip: they fail with the same message.

The slow tier runs on two xdist workers (``make test``: ``-n 2 --dist loadfile
--no-loadscope-reorder``, one module per worker at a time, modules in collection order):
:func:`pytest_collection_modifyitems` moves the modules of :data:`LONG_FIRST` to the front so
that the longest start first and the tier does not end on one long test with a core idle.

(tests/aero keeps its own ``conftest.py``, which its modules import by name: pytest imports
each directory's conftest afresh, so the two do not shadow each other.)
"""

from __future__ import annotations

import contextlib
import io
import math
import os

import pytest

pytest_plugins = ["pytester"]  # tests/report/test_report_browser.py runs inner sessions

#: 8 spanwise x 2 chordwise panels: dt = 5 ms at 100 m/s. Pinned to the thesis's shed
#: placement: the reference figures of the tests built on it (root loci, identification,
#: verification, recordings) were measured with it, and on this non-uniform lattice (panels
#: 0.75/0.25 c, the hinge on a panel line) the default step fraction puts the newest shed
#: vortex 0.125 m behind the trailing edge instead of 0.0625 m, a different discretisation
#: (its flutter speed differs by ~12 m/s, docs/flutter.md). The 8 x 3 lattice runs the default.
COARSE_8X2 = (
    "discretisation.n_chord=2",
    "discretisation.n_span=8",
    "aero.shed_placement=thesis",
)
#: 8 spanwise x 3 chordwise panels.
COARSE_8X3 = ("discretisation.n_span=8", "discretisation.n_chord=3")
#: The several-surfaces tests (tests/*/test_*surfaces.py): the 8 x 2 lattice with a 4-chord
#: wake and 2 + 1 modes; their comparisons are between wings of the same discretisation.
SURFACES_COARSE = (
    *COARSE_8X2,
    "discretisation.wake_length_chords=4",
    "structure.n_bending_modes=2",
    "structure.n_torsion_modes=1",
)
#: The operating point of ``coarse_model_100`` [m/s], [deg] (thesis 5.3).
MODEL_SPEED_M_S, MODEL_ALPHA_DEG = 100.0, 1.2


@pytest.fixture(scope="session")
def coarse_overrides() -> list[str]:
    """The 8 x 2 lattice overrides (a fresh list each session)."""
    return list(COARSE_8X2)


@pytest.fixture(scope="session")
def surface_overrides() -> list[str]:
    """The overrides of the several-surfaces tests (:data:`SURFACES_COARSE`)."""
    return list(SURFACES_COARSE)


@pytest.fixture(scope="session")
def coarse_overrides_3() -> list[str]:
    """The 8 x 3 lattice overrides."""
    return list(COARSE_8X3)


@pytest.fixture(scope="session")
def coarse_case(coarse_overrides):
    """luton1991 on the 8 x 2 lattice."""
    from aeroservo.config import load_case

    return load_case("luton1991", coarse_overrides)


@pytest.fixture(scope="session")
def coarse_case_3(coarse_overrides_3):
    """luton1991 on the 8 x 3 lattice."""
    from aeroservo.config import load_case

    return load_case("luton1991", coarse_overrides_3)


@pytest.fixture(scope="session")
def coarse_model_100(coarse_case):
    """``(case, LinearModel)``: the 8 x 2 case linearised at 100 m/s, 1.2 deg."""
    from aeroservo.linear import linearize

    model = linearize(
        coarse_case, speed_m_s=MODEL_SPEED_M_S, alpha_rad=math.radians(MODEL_ALPHA_DEG)
    )
    return coarse_case, model


@pytest.fixture(scope="session")
def coarse_set_args(coarse_overrides) -> list[str]:
    """The 8 x 2 overrides as command-line ``--set`` pairs."""
    return [arg for item in coarse_overrides for arg in ("--set", item)]


@pytest.fixture(scope="session")
def coarse_set_args_3(coarse_overrides_3) -> list[str]:
    """The 8 x 3 overrides as command-line ``--set`` pairs."""
    return [arg for item in coarse_overrides_3 for arg in ("--set", item)]


# --------------------------------------------------------------------------- the demo
#: What tests/cli/test_demo.py runs: the README's ``make demo`` as shipped (1 s kicks, a 3 s
#: gust pair). Shorter marches are not the demo: 0.4 s is too short a record for the free
#: fit of the kicks (the two-gain law's kicks come out not identified there).
DEMO_ARGS = ("demo",)


@pytest.fixture(scope="session")
def demo_run(tmp_path_factory) -> tuple[int, str, object]:
    """``(exit status, printed text, out directory)`` of one ``aeroservo demo`` run.

    The demo prints on stderr (stdout carries ``--json`` only); rich's console is 250 columns
    wide here so that no printed line wraps. Run once per session, or once per xdist worker
    that runs a test using it: keep those tests in one module (``--dist loadfile`` keeps a
    module on one worker), or the demo runs once per worker.
    """
    from aeroservo.cli import main

    out = tmp_path_factory.mktemp("demo") / "demo"
    printed = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stderr(printed):
        patch.setenv("COLUMNS", "250")
        status = main([*DEMO_ARGS, "--out", str(out)])
    return status, printed.getvalue(), out


# --------------------------------------------------------------------------- the slow tier's order
#: The slow tier's longest modules, longest first, from its run on two workers of 2026-12-25
#: (load 3-16: the seconds inflated, the ranking rough): the demo (its fixture 2209 s),
#: the property test (1254 s), the convergence studies and the near-wake Theodorsen checks
#: (about 370 s each), then 60-130 s each. A module not listed follows them in collection
#: order. The order changes which worker runs a module and when, never a result.
LONG_FIRST = (
    "tests/cli/test_demo.py",
    "tests/test_any_wing.py",
    "tests/aeroelastic/test_convergence.py",
    "tests/aero/test_near_wake.py",
    "tests/coupled/test_march.py",
    "tests/test_benchmark_wings.py",
    "tests/linear/test_linearize.py",
    "tests/design/test_workflow.py",
    "tests/aero/test_shed_placement.py",
    "tests/linear/test_simid.py",
)


def pytest_collection_modifyitems(config, items) -> None:
    """The modules of :data:`LONG_FIRST` first, in its order; the rest keep theirs."""
    rank = {path: i for i, path in enumerate(LONG_FIRST)}
    items.sort(key=lambda item: rank.get(item.nodeid.split("::", 1)[0], len(LONG_FIRST)))


# --------------------------------------------------------------------------- the browser
def in_ci() -> bool:
    """``CI`` set to true (GitHub, GitLab and ``.ci/run`` set ``CI=true``): nothing skips."""
    return os.environ.get("CI", "").strip().lower() in {"1", "true", "yes"}


@pytest.fixture(scope="session")
def chromium() -> str:
    """Path of headless Chromium; skips the test without one (fails under ``CI=true``)."""
    from aeroservo.report.browser import ChromiumNotFoundError, find_chromium

    try:
        return find_chromium()
    except ChromiumNotFoundError as exc:
        if in_ci():
            pytest.fail(f"CI=true, so the browser tests do not skip: {exc}", pytrace=False)
        pytest.skip(str(exc))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """A test that raises ``ChromiumNotFoundError`` itself is skipped with its reason (not CI)."""
    report = yield
    if call.excinfo is None or report.outcome != "failed" or in_ci():
        return report
    from aeroservo.report.browser import ChromiumNotFoundError

    if call.excinfo.errisinstance(ChromiumNotFoundError):
        path, line, _ = item.reportinfo()
        report.outcome = "skipped"
        report.longrepr = (str(path), (line or 0) + 1, f"Skipped: {call.excinfo.value}")
    return report
