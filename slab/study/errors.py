"""The errors of a study."""

from __future__ import annotations


class StudyError(ValueError):
    """A study that cannot be run as asked (bad sweep, bad folder, provenance mismatch)."""


class StudyIncomplete(RuntimeError):
    """Some points were not computed.

    Attributes
    ----------
    failed : dict
        ``{point id: message}`` of the points that raised.
    retryable : dict
        The subset of ``failed`` (and worker deaths) that may pass on a re-run (a worker
        died, memory or I/O ran out, a connection dropped); the other failures are
        deterministic: the same point fails the same way again.
    """

    def __init__(self, message: str, failed: dict | None = None, retryable: dict | None = None):
        super().__init__(message)
        self.failed = dict(failed or {})
        self.retryable = dict(retryable or {})

    @property
    def deterministic(self) -> dict:
        """The failures that a re-run repeats."""
        return {k: v for k, v in self.failed.items() if k not in self.retryable}


class CorruptResult(Exception):
    """A result file that cannot be trusted (truncated, altered or unfinished)."""
