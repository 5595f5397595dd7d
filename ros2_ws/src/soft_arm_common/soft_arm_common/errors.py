"""Typed errors shared by every soft_arm package. Each message names the field and the value."""
from __future__ import annotations


class ParameterError(ValueError):
    """An invalid parameter or scenario field; the message names the field and the value."""


class InputError(ValueError):
    """An invalid message from the graph (wrong length, non-finite, wrong grid, stale stamp, ...)."""
