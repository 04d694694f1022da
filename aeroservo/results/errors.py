"""Errors of results files and checkpoints (defined in :mod:`aeroservo.errors`)."""

from aeroservo.errors import ResultsFileError

__all__ = ["ResultsFileError"]
