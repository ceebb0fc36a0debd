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

import contextlib
import warnings


class ModelWarning(UserWarning):
    """A model's warning about its own result (base class of all such warnings)."""


class AccuracyWarning(ModelWarning):
    """The accuracy a caller requested was not reached (the result is returned anyway)."""


# ----------------------------------------------------------------------------- errors


def _rebuild_error(cls, args, state):
    exc = cls.__new__(cls, *args)
    BaseException.__init__(exc, *args)
    exc.__dict__.update(state)
    return exc


class PicklableError:
    """Mixin of an exception whose ``__init__`` takes more than its message: pickle
    rebuilds it from its ``args`` and attributes, not by calling ``__init__`` with the
    message alone (which fails, and a process pool whose worker raised it then reports a
    dead worker instead of the error)."""

    def __reduce__(self):
        return _rebuild_error, (type(self), self.args, dict(self.__dict__))


# ----------------------------------------------------------------------------- records


def record_of(message, category, stage: str = "") -> dict:
    """A model warning as a plain, JSON-serialisable record: ``category`` (the class
    name), ``message`` (on one line), ``stage`` (where it was raised, e.g. ``"continuum
    solution"``) and ``accuracy`` (an :class:`AccuracyWarning`: the requested accuracy
    was not reached)."""
    return {"category": category.__name__, "message": " ".join(str(message).split()), "stage": str(stage),
            "accuracy": bool(issubclass(category, AccuracyWarning))}


@contextlib.contextmanager
def recording(into: list, stage: str = "", *, reemit: bool = True):
    """Record every :class:`ModelWarning` raised inside the block in ``into`` (records of
    :func:`record_of`), each occurrence (no once-per-location filtering).

    ``reemit``: warn them again after the block, so that the caller's filters and
    handlers see them too; ``False`` when the caller reports them itself (the command
    line prints them from the result files, whatever process computed them).  Warnings
    that are not model warnings always pass through unchanged."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ModelWarning)
        yield into
    for w in caught:
        if issubclass(w.category, ModelWarning):
            into.append(record_of(w.message, w.category, stage))
            if not reemit:
                continue
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno, source=w.source)
