"""The Examples sections of the headline functions' docstrings run (doctest).

Examples that take seconds (a march, a linearisation, an identification) are marked
``+SKIP``; docs/python-api.md is the executed walk-through of those (tests/test_python_api_docs.py).
"""

from __future__ import annotations

import doctest
import importlib
import inspect
import pkgutil

import pytest

MODULES = (
    "aeroservo.config.loader",
    "aeroservo.config.ranges",
    "aeroservo.aero.lattice",
    "aeroservo.aero.gusts",
    "aeroservo.coupled.march",
    "aeroservo.lti.reduction",
    "aeroservo.linear.simid",
    "aeroservo.aeroelastic.flutter",
    "aeroservo.aeroelastic.pk",
    "aeroservo.aeroelastic.velocity_locus",
    "aeroservo.aeroelastic.wing_loci",
    # HOUSE23: the one homes of the version, the damping ratio, Tustin and the case stamp
    "aeroservo.version",
    "aeroservo.fileio",
    "aeroservo.lti.tracking",
    "aeroservo.controllers.base",
    "aeroservo.controllers.files",
    "aeroservo.design.closed_loop",
    "aeroservo.cli.common",
    "aeroservo.design.authority",
    "aeroservo.design.certificate",
    "aeroservo.design.gla",
    "aeroservo.design.lqg",
    "aeroservo.design.output_feedback",
    "aeroservo.design.plant",
    "aeroservo.design.reduce",
    "aeroservo.design.region",
    "aeroservo.design.spec",
    "aeroservo.design.stabilise",
    "aeroservo.report.browser",
    "aeroservo.report.figures",
    "aeroservo.report.model",
    "aeroservo.report.writer",
    "aeroservo.workflows.design",
    "aeroservo.workflows.envelope",
    "aeroservo.workflows.lqg_points",
    "aeroservo.workflows.stages",
    "aeroservo.workflows.store",
    "aeroservo.demo",
    "aeroservo.verify.checks",
    "aeroservo.verify.clearance",
    "aeroservo.verify.envelope",
    "aeroservo.verify.fit",
    "aeroservo.verify.gust_loads",
    "aeroservo.verify.ladder",
    "aeroservo.verify.laws",
    "aeroservo.verify.locus",
    "aeroservo.verify.point",
    "aeroservo.verify.ramp",
    "aeroservo.verify.report",
    "aeroservo.verify.results",
    "aeroservo.verify.runs",
    "aeroservo.verify.stats",
    "aeroservo.verify.surfaces",
    "aeroservo.verify.task",
    "aeroservo.verify.monte_carlo",
    "aeroservo.verify.uncertainty",
)

#: issue 23 item 3: every public function of these packages carries an Examples section
DOCUMENTED_PACKAGES = ("design", "workflows", "verify", "report")


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
    assert result.attempted > 0, f"{name} has no examples"


def _public_functions(package: str):
    pkg = importlib.import_module(f"aeroservo.{package}")
    for info in pkgutil.iter_modules(pkg.__path__):
        module = importlib.import_module(f"aeroservo.{package}.{info.name}")
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if inspect.isfunction(obj) and obj.__module__ == module.__name__:
                yield f"{module.__name__}.{name}", obj


@pytest.mark.parametrize("package", DOCUMENTED_PACKAGES)
def test_every_public_function_has_an_example(package):
    missing = [n for n, f in _public_functions(package) if "Examples" not in (f.__doc__ or "")]
    assert not missing, f"public functions with no Examples section: {missing}"


@pytest.mark.parametrize("package", DOCUMENTED_PACKAGES)
def test_every_module_of_the_documented_packages_runs_its_examples(package):
    pkg = importlib.import_module(f"aeroservo.{package}")
    names = {f"aeroservo.{package}.{info.name}" for info in pkgutil.iter_modules(pkg.__path__)}
    with_examples = {n for n in names if any(True for _ in _public_functions_of(n))}
    assert with_examples <= set(MODULES), sorted(with_examples - set(MODULES))


def _public_functions_of(module_name: str):
    module = importlib.import_module(module_name)
    for name in getattr(module, "__all__", ()):
        obj = getattr(module, name)
        if inspect.isfunction(obj) and obj.__module__ == module.__name__:
            yield obj
