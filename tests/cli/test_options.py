"""The options' one home (``aeroservo.cli.options``) and the helpers the commands share.

References: the case the library loads itself (``config.load_case`` with the same overrides),
click's own view of each command's parameters, and the executor's documented defaults.
"""

from __future__ import annotations

import doctest
import importlib

import pytest
import typer

from aeroservo.cli import _COMMANDS, main
from aeroservo.cli import options as opt
from aeroservo.cli.common import check_alpha_or_trim, executor_options
from aeroservo.config import case_to_toml, load_case
from aeroservo.errors import ArgumentError, CaseError

#: every command that takes a CASE (all but demo, compile and case list)
CASE_COMMANDS = [
    (module, function)
    for module, function, _, _ in _COMMANDS
    if function not in ("demo", "compile_command", "list_cases")
]


@pytest.mark.parametrize("name", ["aeroservo.cli.options", "aeroservo.cli.common"])
def test_docstring_examples_run(name):
    result = doctest.testmod(
        importlib.import_module(name), optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE
    )
    assert result.failed == 0 and result.attempted > 0


@pytest.mark.parametrize(("module", "function"), CASE_COMMANDS)
def test_every_case_command_takes_case_first_and_set_json_last(module, function):
    fn = getattr(importlib.import_module(f"aeroservo.cli.{module}"), function)
    command = typer.main.get_command_from_info(
        typer.models.CommandInfo(callback=fn),
        pretty_exceptions_short=True,
        rich_markup_mode=None,
    )
    params = command.params
    assert params[0].param_type_name == "argument" and params[0].name == "case"
    assert all(p.param_type_name == "option" for p in params[1:])
    flags = [p.opts[0] for p in params[1:]]
    tail = ["--set"] if function == "show" else ["--set", "--json"]
    assert flags[-len(tail) :] == tail
    assert len(set(flags)) == len(flags), f"{function}: an option declared twice"
    assert "--set" not in flags[: -len(tail)] and "--json" not in flags[: -len(tail)]


def test_case_and_overrides_reach_the_command_as_the_library_loads_them(capsys):
    overrides = ["flight.air_density_kg_m3=1.1", "sections.cg_offset_m=0.05"]
    argv = ["case", "show", "luton1991", *(w for o in overrides for w in ("--set", o))]
    assert main(argv) == 0
    assert capsys.readouterr().out == case_to_toml(load_case("luton1991", overrides))


def test_a_case_ref_loads_lazily_and_names_the_bad_field():
    ref = opt.CaseRef("luton1991", ("flight.air_density_kg_m3=-1",))  # nothing loaded yet
    with pytest.raises(CaseError, match="air_density_kg_m3"):
        ref.load()


def test_a_bad_case_is_one_line_and_exit_status_2(capsys):
    assert main(["static", "no-such-wing", "--speed", "50"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and "no-such-wing" in err[0]


def test_the_registered_app_lists_every_command(capsys):
    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    for _, _, name, group in _COMMANDS:
        assert name in text or group == "case"


def test_executor_defaults_serial_unless_asked():
    assert executor_options(None, None).serial  # flutter, verify: serial when absent
    assert executor_options(None, None, serial=False).workers is None  # sweep: one per core
    assert executor_options(2, None).workers == 2
    with pytest.raises(CaseError, match="exclude each other"):
        executor_options(2, "tcp://127.0.0.1:8786")


@pytest.mark.parametrize(
    ("alpha_deg", "trim_lift_N", "needle"),
    [(1.0, 100.0, "exclude each other"), (30.0, None, "|alpha| < 30"), (float("nan"), None, "nan")],
)
def test_alpha_or_trim_is_checked_once_for_every_speed_sweep(alpha_deg, trim_lift_N, needle):
    with pytest.raises(ArgumentError) as raised:
        check_alpha_or_trim(alpha_deg, trim_lift_N)
    assert needle in str(raised.value)
    check_alpha_or_trim(-29.9, None)
    check_alpha_or_trim(None, 7819.0)
