"""Workflows: one layer above the analyses, chaining them for a user task."""

from aeroservo.workflows.design import DesignResult, design_controller

__all__ = ["DesignResult", "design_controller"]
