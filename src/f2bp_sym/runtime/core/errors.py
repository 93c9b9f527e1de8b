"""Exceptions raised by the runtime for bad input."""

from __future__ import annotations


class F2BPInputError(ValueError):
    """Bad input: the message names the offending field (and file, where there is one) and value."""
