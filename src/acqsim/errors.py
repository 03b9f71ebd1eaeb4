"""Exceptions that end a command with one line and exit status 2."""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(Exception):
    """Bad input found past parsing: a run directory, a log file, a flag value.

    ``str()`` is one line naming the file or flag and what is wrong.
    """
