"""``aeroservo compile``: compile the numba kernels ahead, and the first run's one-line notice.

The kernels and their compilation are the library's (:mod:`aeroservo.kernels`:
``kernel_table``, ``compile_kernels``); this command calls it under a progress display and
prints one row per kernel. Without it the first command compiles what it uses and says so in
one line on stderr (:func:`announce_first_compile`, installed by :func:`aeroservo.cli.main`
for the command line; silent under ``--json``).
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import json
import sys

from aeroservo.cli import options as opt
from aeroservo.kernels import compile_kernels
from aeroservo.progress import progress_display

__all__ = ["FIRST_COMPILE_NOTICE", "announce_first_compile", "compile_command"]

#: The line the first command on a cold cache prints on stderr (once per process).
FIRST_COMPILE_NOTICE = (
    "aeroservo: compiling the numba kernels once (first run on this cache, up to a minute; "
    "later runs load them; 'aeroservo compile' does it ahead)"
)


def compile_command(json_output: opt.JsonOpt = False) -> None:
    """Compile the numba kernels ahead (once per installation and cache), naming each."""
    with progress_display(json_output=json_output) as progress:
        rows = compile_kernels(progress)
    total = sum(row["seconds"] for row in rows)
    cpu = sum(row["cpu_seconds"] for row in rows)
    if json_output:
        print(json.dumps({"kernels": rows, "total_seconds": total, "total_cpu_seconds": cpu}))
        return
    print(f"{'kernel':<40} {'':<8} {'wall':>8} {'CPU':>8}")
    for row in rows:
        how = "compiled" if row["compiled"] else "cached"
        print(f"{row['name']:<40} {how:<8} {row['seconds']:7.2f}s {row['cpu_seconds']:7.2f}s")
    print(f"{'total':<40} {'':<8} {total:7.2f}s {cpu:7.2f}s")


_announced = False


def _listener_class():
    from numba.core import event

    class FirstCompile(event.Listener):
        """Prints :data:`FIRST_COMPILE_NOTICE` when an aeroservo kernel is first compiled."""

        def on_start(self, ev) -> None:
            global _announced
            dispatcher = ev.data.get("dispatcher")
            module = getattr(getattr(dispatcher, "py_func", None), "__module__", "")
            if not _announced and module.startswith("aeroservo."):
                _announced = True
                print(FIRST_COMPILE_NOTICE, file=sys.stderr, flush=True)

        def on_end(self, ev) -> None:
            """Nothing to do when a compile ends."""

    return FirstCompile


def _install_listener() -> None:
    from numba.core import event

    event.register("numba:compile", _listener_class()())


class _AfterNumba(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Installs the listener right after ``numba`` is imported (the CLI does not import numba
    itself: ``aeroservo case show`` or ``--help`` stay as fast as they were)."""

    def __init__(self) -> None:
        self.loader = None

    def find_spec(self, name, path=None, target=None):
        if name != "numba":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None:
            return spec
        self.loader = spec.loader
        spec.loader = self
        return spec

    def create_module(self, spec):
        return self.loader.create_module(spec)

    def exec_module(self, module) -> None:
        self.loader.exec_module(module)
        _install_listener()


def announce_first_compile(argv: list[str] | None) -> None:
    """Say in one line on stderr when this process compiles an aeroservo kernel (cold cache).

    Silent under ``--json`` and for ``aeroservo compile`` (which names each kernel itself).
    The listener is installed when numba is imported, so commands that never import it
    (``case show``, ``--help``) do not pay numba's import time.

    Parameters
    ----------
    argv : list of str or None
        The command line's arguments (``sys.argv[1:]`` when None).
    """
    words = list(sys.argv[1:] if argv is None else argv)
    if "--json" in words or (words and words[0] == "compile"):
        return
    if "numba" in sys.modules:
        _install_listener()
    elif not any(isinstance(finder, _AfterNumba) for finder in sys.meta_path):
        sys.meta_path.insert(0, _AfterNumba())
