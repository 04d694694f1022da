"""Workflows: one layer above the analyses, chaining them for a user task."""
