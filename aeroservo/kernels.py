"""The cached numba kernels of the package, and compiling them ahead of the first run.

The aerodynamic and frequency-response kernels are numba functions cached on disk
(``cache=True``: beside the sources in ``__pycache__``, or in ``NUMBA_CACHE_DIR``). The first
call of each after an install compiles it (seconds per kernel, tens of seconds in all:
docs/linear-models.md, "First run: compiling the kernels"); later processes load it from the
cache in milliseconds. :func:`compile_kernels` compiles every kernel of
:data:`KERNEL_MODULES` for the argument types its module lists (``KERNELS``), so that the wait
happens once, when the user chooses (``aeroservo compile`` calls it and prints the table).

The layer sits above ``aero`` and ``lti``, whose modules hold the kernels; nothing below it
imports it.
"""

from __future__ import annotations

import importlib
import time
from typing import Any

from aeroservo.progress import ProgressCallback, notify

__all__ = ["KERNEL_MODULES", "compile_kernels", "kernel_table"]

#: The modules whose ``KERNELS`` table lists their cached numba kernels: name ->
#: (dispatcher, argument-type tuples the library calls it with).
KERNEL_MODULES = (
    "aeroservo.aero.biot_savart",
    "aeroservo.aero.wake_far_field",
    "aeroservo.lti.frequency",
)


def kernel_table() -> list[tuple[str, Any, tuple]]:
    """``(qualified name, dispatcher, signatures)`` of every kernel of :data:`KERNEL_MODULES`.

    Returns
    -------
    list of tuple
        ``("biot_savart.grid_velocity_parallel", dispatcher, (argument types, ...))``, in the
        modules' order.

    Examples
    --------
    >>> from aeroservo.kernels import kernel_table
    >>> rows = kernel_table()
    >>> rows[0][0]
    'biot_savart.induced_velocity_parallel'
    >>> all(len(signatures) >= 1 for _, _, signatures in rows)
    True
    """
    # imported by name: the modules are the table (KERNEL_MODULES), and importing them here,
    # not at the top, keeps ``import aeroservo.kernels`` free of numba
    rows = []
    for module_name in KERNEL_MODULES:
        module = importlib.import_module(module_name)
        short = module_name.rpartition(".")[2]
        for name, (dispatcher, signatures) in module.KERNELS.items():
            rows.append((f"{short}.{name}", dispatcher, tuple(signatures)))
    return rows


def _misses(dispatcher) -> int:
    return sum(dispatcher.stats.cache_misses.values())


def compile_kernels(progress: ProgressCallback | None = None) -> list[dict]:
    """Compile (or load from the cache) every kernel for every signature its module lists.

    Parameters
    ----------
    progress : ProgressCallback, optional
        Called as ``progress(name, 0, 1)`` before and ``progress(name, 1, 1)`` after each
        kernel (``name`` as in :func:`kernel_table`).

    Returns
    -------
    list of dict
        Per kernel: ``name``, ``signatures`` (count), ``seconds`` and ``cpu_seconds`` (wall
        and CPU time of this call; on a loaded machine the CPU time is the kernel's cost),
        ``compiled`` (True when at least one signature was compiled, False when all were
        loaded from the disk cache or already in memory).

    Examples
    --------
    A cold cache compiles for up to a minute; a warm one loads in milliseconds:

    >>> from aeroservo.kernels import compile_kernels, kernel_table
    >>> rows = compile_kernels()  # doctest: +SKIP
    >>> [row["name"] for row in rows] == [name for name, _, _ in kernel_table()]  # doctest: +SKIP
    True
    """
    rows = []
    for name, dispatcher, signatures in kernel_table():
        notify(progress, name, 0, 1)
        before = _misses(dispatcher)
        t0, c0 = time.perf_counter(), time.process_time()
        for signature in signatures:
            dispatcher.compile(signature)
        rows.append(
            {
                "name": name,
                "signatures": len(signatures),
                "seconds": time.perf_counter() - t0,
                "cpu_seconds": time.process_time() - c0,
                "compiled": _misses(dispatcher) > before,
            }
        )
        notify(progress, name, 1, 1)
    return rows
