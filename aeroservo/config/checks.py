"""Checks of single numbers given to the wing's models: one home for the message they raise.

A failed check raises :class:`~aeroservo.errors.CaseError` with a one-line message that names
the field, the value and what is allowed.

Examples
--------
>>> from aeroservo.config.checks import finite_number, integer_in_range
>>> finite_number("2.5", "gust.amplitude_m_s")
2.5
>>> integer_in_range(3, "derivative", 0, 4)
3
"""

from __future__ import annotations

import math

import numpy as np

from aeroservo.errors import CaseError

__all__ = ["finite_number", "integer_in_range"]


def finite_number(value, field: str, *, positive: bool = False, nonnegative: bool = False) -> float:
    """``value`` as a finite float, or a :class:`~aeroservo.errors.CaseError` naming ``field``.

    Parameters
    ----------
    value : object
        Anything ``float()`` accepts (a number, a numeric string).
    field : str
        The name the message gives the value (``"one_minus_cosine.speed_m_s"``).
    positive, nonnegative : bool
        Also require ``value > 0`` or ``value >= 0``.

    Returns
    -------
    float
        ``float(value)``, checked.

    Examples
    --------
    >>> from aeroservo.config.checks import finite_number
    >>> finite_number(float("nan"), "on_time_s")
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: on_time_s=nan is not allowed; must be finite
    """
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise CaseError(f"{field}={value!r} is not allowed; must be a number") from None
    if not math.isfinite(number):
        raise CaseError(f"{field}={value!r} is not allowed; must be finite")
    if positive and number <= 0.0:
        raise CaseError(f"{field}={value!r} is not allowed; must be > 0")
    if nonnegative and number < 0.0:
        raise CaseError(f"{field}={value!r} is not allowed; must be >= 0")
    return number


def integer_in_range(value, field: str, low: int, high: int) -> int:
    """``value`` as an int from ``low`` to ``high`` (both included), or a ``CaseError``.

    A bool is not an integer here, nor is a float with an integral value.

    Parameters
    ----------
    value : object
        A Python or numpy integer.
    field : str
        The name the message gives the value.
    low, high : int
        The allowed range, inclusive.

    Returns
    -------
    int
        The value as a Python int.

    Examples
    --------
    >>> from aeroservo.config.checks import integer_in_range
    >>> integer_in_range(2.0, "n_modes", 1, 60)
    Traceback (most recent call last):
    ...
    aeroservo.errors.CaseError: n_modes = 2.0: expected an integer from 1 to 60
    """
    if (
        isinstance(value, bool)
        or not isinstance(value, int | np.integer)
        or not low <= value <= high
    ):
        raise CaseError(f"{field} = {value!r}: expected an integer from {low} to {high}")
    return int(value)
