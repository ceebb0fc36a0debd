"""Warnings a model raises about its own answer.

Every warning that says something about the quality of a result (a tolerance not met,
load dropped on floppy particles, a near-singular material, a self-check that failed)
derives from :class:`ModelWarning`, so that a caller, the command line above all, can
collect all of them with one filter, show each in one line, record them in its result
files, and decide an exit code, without knowing every model's warning classes.

:class:`AccuracyWarning` is the subclass for "the requested accuracy was not reached":
the command line exits non-zero on it when a scene asked for that accuracy.
"""

from __future__ import annotations


class ModelWarning(UserWarning):
    """A model's warning about its own result (base class of all such warnings)."""


class AccuracyWarning(ModelWarning):
    """The accuracy a caller requested was not reached (the result is returned anyway)."""
