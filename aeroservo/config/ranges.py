"""Ranges given as text: ``start:stop:step`` or a comma list (speeds, gain scales, grids)."""

from __future__ import annotations

import math

import numpy as np

from aeroservo.errors import ArgumentError

__all__ = ["parse_range"]

#: Tolerance, in steps, with which ``stop`` counts as reached by ``start + n step``
#: (``0:1:0.1`` includes 1.0 despite the rounding of 0.1).
_STOP_TOLERANCE_STEPS = 1e-9


def _values(text: str) -> np.ndarray:
    if ":" in text:
        parts = [float(p) for p in text.split(":")]
        if len(parts) != 3:
            raise ValueError
        start, stop, step = parts
        if not (step > 0 and stop > start):
            raise ValueError
        n = int(math.floor((stop - start) / step + _STOP_TOLERANCE_STEPS)) + 1
        return start + step * np.arange(n)
    return np.array([float(p) for p in text.split(",") if p.strip()])


def parse_range(
    text: str,
    name: str,
    *,
    minimum: float | None = None,
    inclusive: bool = True,
    unit: str = "",
    min_count: int = 2,
) -> np.ndarray:
    """Parse ``start:stop:step`` (stop included) or a comma list into an increasing array.

    Parameters
    ----------
    text : str
        ``"40:160:5"`` (start, stop, step; ``step > 0``, ``stop > start``; ``stop`` is
        included when it lies on the grid) or ``"50,75,100"``.
    name : str
        Name of the argument, for the message (``"--speeds"``, ``"scales"``).
    minimum : float, optional
        Lower bound of the values; ``None``: no bound.
    inclusive : bool
        Whether a value may equal ``minimum`` (``False``: every value must exceed it).
    unit : str
        Unit of the values for the message (``"m/s"``); ``""``: none.
    min_count : int
        Fewest values accepted (a single flutter speed is a valid sweep; a locus needs two).

    Returns
    -------
    ndarray, shape (n,)
        At least ``min_count`` finite, strictly increasing values (in the unit of ``text``).

    Raises
    ------
    aeroservo.errors.ArgumentError
        One line naming the argument, the text and what is allowed.

    Examples
    --------
    >>> parse_range("0:1:0.25", "--scale").tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> parse_range("50,75,100", "--speeds", minimum=0.0, inclusive=False, unit="m/s").tolist()
    [50.0, 75.0, 100.0]
    """
    suffix = f" [{unit}]" if unit else ""
    try:
        values = _values(text)
    except ValueError:
        raise ArgumentError(
            f"{name} = {text!r}: give start:stop:step with step > 0 and stop > start "
            f"(e.g. 40:160:5) or a comma list (e.g. 50,75,100){suffix}"
        ) from None
    if values.size < min_count or not np.all(np.isfinite(values)):
        what = "one finite value" if min_count == 1 else f"at least {min_count} finite values"
        raise ArgumentError(f"{name} = {text!r}: need {what}{suffix}")
    if np.any(np.diff(values) <= 0):
        raise ArgumentError(f"{name} = {text!r}: values must increase strictly{suffix}")
    if minimum is not None:
        low = values < minimum if inclusive else values <= minimum
        if np.any(low):
            relation = ">=" if inclusive else ">"
            raise ArgumentError(
                f"{name} = {text!r}: all values must be {relation} {minimum:g}{suffix}"
            )
    return values
