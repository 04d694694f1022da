"""Exceptions with one-line, user-facing messages.

Every error a user can trigger by bad input is a :class:`AeroservoError`; the CLI turns it into
one line on stderr and exit status 2. Messages name the field, the value and what is allowed.
"""

__all__ = [
    "AeroservoError",
    "ArgumentError",
    "CaseError",
    "DivergenceError",
    "ModelRangeError",
    "ResultsFileError",
    "SolverError",
]


class AeroservoError(Exception):
    """Base class: an error whose message is fit to show a user as it is."""


class CaseError(AeroservoError, ValueError):
    """Invalid case file or case field (field, value, allowed range in the message)."""


class ArgumentError(AeroservoError, ValueError):
    """Invalid argument of a command or a library call that is not a case field.

    Command-line options (``--gains``, ``--speeds``, ``--gust``, ...) and ranges given as
    text (:func:`aeroservo.config.parse_range`) raise it; the message names the argument,
    the value and what is allowed.
    """


class DivergenceError(AeroservoError, ArithmeticError):
    """A static iteration or a time march left the model's range of validity.

    Attributes
    ----------
    step : int or None
        Index of the step (or iteration) at which it was detected.
    cause : str
        Short description of the cause (``"nan"``, ``"tip deflection 45 % of span"``, ...).
    """

    def __init__(self, message: str, *, step: int | None = None, cause: str = ""):
        super().__init__(message)
        self.step = step
        self.cause = cause


class ModelRangeError(DivergenceError):
    """The model was driven out of its range of validity (a tip deflection or twist beyond
    the limits of the small-strain structure and the attached-flow aerodynamics).

    A :class:`DivergenceError` (code that catches divergence catches it too), with ``cause``
    naming the quantity (``"deflection beyond validity"``, ``"twist beyond validity"``).
    """


class SolverError(AeroservoError, RuntimeError):
    """A numerical procedure failed to converge (with the reason in the message)."""


class ResultsFileError(AeroservoError, ValueError):
    """A results file or checkpoint is missing, of the wrong kind, or corrupt."""
