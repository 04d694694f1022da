"""The Examples sections of the headline functions' docstrings run (doctest).

Examples that take seconds (a march, a linearisation, an identification) are marked
``+SKIP``; docs/python-api.md is the executed walk-through of those (tests/test_python_api_docs.py).
"""

from __future__ import annotations

import doctest
import importlib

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
    "aeroservo.design.lqg",
    "aeroservo.design.output_feedback",
    "aeroservo.design.plant",
    "aeroservo.design.reduce",
    "aeroservo.design.region",
    "aeroservo.design.spec",
    "aeroservo.report.figures",
    "aeroservo.report.model",
    "aeroservo.report.writer",
    "aeroservo.workflows.design",
    "aeroservo.workflows.envelope",
    "aeroservo.workflows.lqg_points",
    "aeroservo.workflows.stages",
    "aeroservo.workflows.store",
    "aeroservo.demo",
)


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples_run(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples failed in {name}"
    assert result.attempted > 0, f"{name} has no examples"
