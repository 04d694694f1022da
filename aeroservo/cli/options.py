"""The command-line options, each declared once, and the CASE/``--set``/``--json`` frame.

An option is an ``Annotated`` alias (:func:`option`): a command's parameter
``trim_lift_N: TrimLiftOpt = None`` is the option ``--trim-lift-N`` with its type and help.
The aliases here are those two or more commands take; an option only one command takes is
declared beside that command, with :func:`option` too. :func:`case_command` gives a command
the parts every command on a case has: the ``CASE`` argument first, ``--set`` and ``--json``
last.

Examples
--------
>>> from typing import get_args
>>> kind, info = get_args(option(float, "--speed", "Freestream speed [m/s]."))
>>> kind, info.help
(<class 'float'>, 'Freestream speed [m/s].')
"""

from __future__ import annotations

import functools
import inspect
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import typer

__all__ = [
    "ActuatorTauOpt",
    "AlphaDegOpt",
    "CaseArg",
    "CaseRef",
    "DisturbTwistOpt",
    "FixedAlphaDegOpt",
    "GainConventionOpt",
    "GainsOpt",
    "GustAmplitudeOpt",
    "GustLengthOpt",
    "GustOpt",
    "GustSeedOpt",
    "JsonOpt",
    "MarchDurationOpt",
    "NonlinearOpt",
    "RerunOpt",
    "SetOpt",
    "SpeedOpt",
    "SpeedTolOpt",
    "SpeedsOpt",
    "TrimLiftOpt",
    "TrimLiftPerSpeedOpt",
    "TrimStartAlphaDegOpt",
    "case_command",
    "option",
    "scheduler_option",
    "workers_option",
]


def option(kind: Any, flag: str, text: str, **details: Any) -> Any:
    """The alias ``Annotated[kind, typer.Option(flag, help=text, **details)]`` of one option.

    Parameters
    ----------
    kind : type
        The option's Python type (``float``, ``Path | None``, ...).
    flag : str
        Its name on the command line, e.g. ``"--speed"`` (``"--a/--b"`` for a switch pair).
    text : str
        Its help, with the unit in brackets where it has one.
    **details
        Further keywords of :func:`typer.Option` (``min=0.0``, ...).
    """
    return Annotated[kind, typer.Option(flag, help=text, **details)]


CaseArg = Annotated[
    str,
    typer.Argument(help="Case: a preset name (e.g. luton1991) or the path of a TOML case file."),
]
SetOpt = option(
    list[str] | None,
    "--set",
    "Override a case field, dotted.key=value (e.g. --set flight.air_density_kg_m3=1.225). "
    "Repeatable.",
)
JsonOpt = option(bool, "--json", "Print one JSON object on stdout (for scripts).")

SpeedOpt = option(float, "--speed", "Freestream speed [m/s].")
SpeedsOpt = option(str, "--speeds", "Speeds start:stop:step or a comma list [m/s].")
SpeedTolOpt = option(
    float,
    "--speed-tol-m-s",
    "Width of the final bisection bracket of the speed sought (UVLM flutter, static "
    "divergence) [m/s].",
)
AlphaDegOpt = option(float, "--alpha-deg", "Root angle of attack [deg].")
#: ``--alpha-deg`` beside ``--trim-lift-N`` (static, linearize): the trim's start value.
TrimStartAlphaDegOpt = option(
    float, "--alpha-deg", "Root angle of attack [deg] (start value with --trim-lift-N)."
)
#: ``--alpha-deg`` of the speed sweeps (flutter, verify): the angle held at every speed.
FixedAlphaDegOpt = option(float | None, "--alpha-deg", "Fixed root angle of attack [deg].")
TrimLiftOpt = option(
    float | None,
    "--trim-lift-N",
    "Trim the angle of attack to this lift of the modelled wing [N].",
)
TrimLiftPerSpeedOpt = option(
    float | None, "--trim-lift-N", "Re-trim the angle at every speed to this lift [N]."
)
NonlinearOpt = option(
    bool,
    "--nonlinear/--linear",
    "Large-curvature bending terms (thesis eq. 3.12) or the linear beam.",
)

GainsOpt = option(
    str | None,
    "--gains",
    "G1,G2 of the velocity law (thesis eq. 5.1); SI: G1 [rad/(m/s)], G2 [s] "
    "(see --gain-convention).",
)
GainConventionOpt = option(
    str,
    "--gain-convention",
    "si | thesis (non-dimensional rates, beta in rad) | thesis-deg (beta in deg).",
)
ActuatorTauOpt = option(
    float,
    "--actuator-tau-s",
    "First-order actuator lag between command and aileron [s]; 0 = ideal.",
    min=0.0,
)
DisturbTwistOpt = option(
    float,
    "--disturb-twist-deg",
    "Initial extra tip twist through the first torsion mode [deg].",
)

#: ``--duration-s`` of the commands that run one march or more of a set length
MarchDurationOpt = option(float, "--duration-s", "Simulated time of each march [s].")
GustOpt = option(str | None, "--gust", "random | 1-cos | dryden | von-karman | sharp-edged.")
GustAmplitudeOpt = option(
    float,
    "--gust-amplitude-m-s",
    "random: max |w| [m/s]; 1-cos/sharp-edged: peak [m/s]; dryden/von-karman: sigma [m/s].",
)
GustLengthOpt = option(
    float,
    "--gust-length-m",
    "1-cos: gradient length H [m]; dryden/von-karman: turbulence scale L [m].",
)
GustSeedOpt = option(int, "--gust-seed", "Seed of random gusts and turbulence.")
RerunOpt = option(
    Path | None, "--rerun", "Write a Rerun recording (.rrd) of every run: wing, wake and series."
)


def workers_option(runs: str, absent: str) -> Any:
    """``--workers N``: ``runs`` on N local dask worker processes; ``absent`` says the default."""
    return option(
        int | None,
        "--workers",
        f"Run {runs} on N local dask worker processes, numba/BLAS threads = cores // N each "
        f"[-]; {absent}.",
    )


def scheduler_option(runs: str) -> Any:
    """``--scheduler ADDRESS``: ``runs`` on a running dask cluster."""
    return option(
        str | None,
        "--scheduler",
        f"Run {runs} on a running dask scheduler, e.g. tcp://127.0.0.1:8786 (excludes --workers).",
    )


@dataclass(frozen=True)
class CaseRef:
    """The CASE argument and its ``--set`` overrides, resolved when the command asks.

    Examples
    --------
    >>> CaseRef("luton1991", ("flight.air_density_kg_m3=1.0",)).load().flight.air_density_kg_m3
    1.0
    """

    #: a preset name or the path of a TOML case file
    source: str
    #: the ``--set`` overrides, ``dotted.key=value`` each, in the order given
    overrides: tuple[str, ...] = ()

    def load(self):
        """The validated :class:`aeroservo.config.WingCase` (one-line CaseError otherwise)."""
        # imported here, not at the top: the CLI's start (every command registered) stays fast
        from aeroservo.config import load_case

        return load_case(self.source, list(self.overrides))


def _parameter(name: str, annotation: Any, default: Any = inspect.Parameter.empty):
    return inspect.Parameter(
        name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=annotation
    )


def case_command(command):
    """``command`` with the ``CASE`` argument first, ``--set`` and ``--json`` last.

    ``command``'s first parameter receives the case as a :class:`CaseRef` (CASE and the
    ``--set`` overrides; ``.load()`` validates it where the command chooses); a parameter
    named ``as_json`` becomes ``--json``. Typer reads the returned function's signature, so
    the command declares only the options of its own.

    Examples
    --------
    >>> import inspect
    >>> @case_command
    ... def show(case, speed: SpeedOpt = 1.0, *, as_json: bool = False):
    ...     return case, speed, as_json
    >>> list(inspect.signature(show).parameters)
    ['case', 'speed', 'overrides', 'as_json']
    >>> show(case="luton1991", speed=2.0, overrides=["a.b=1"], as_json=True)
    (CaseRef(source='luton1991', overrides=('a.b=1',)), 2.0, True)
    """
    own = list(inspect.signature(command).parameters.values())[1:]
    takes_json = any(p.name == "as_json" for p in own)
    parameters = [
        _parameter("case", CaseArg),
        *(p.replace(kind=inspect.Parameter.KEYWORD_ONLY) for p in own if p.name != "as_json"),
        _parameter("overrides", SetOpt, None),
        *([_parameter("as_json", JsonOpt, False)] if takes_json else []),
    ]

    @functools.wraps(command)
    def run(*, case: str, overrides: list[str] | None = None, **options: Any):
        return command(CaseRef(case, tuple(overrides or ())), **options)

    run.__signature__ = inspect.Signature(parameters, return_annotation=None)
    # typer resolves the annotations of ``run`` in ``command``'s module (``__wrapped__``)
    run.__annotations__ = {p.name: p.annotation for p in parameters}
    return run
