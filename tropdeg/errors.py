"""The error policy: three kinds of failure, kept apart.

* :class:`TropdegError` — caused by input or environment (bad input, a missing external tool,
  a corrupted cache file).  Its message is one line that names the problem and the fix; the
  CLI prints it without a traceback and exits with status 2 (a failed check: 1).
* :class:`InternalError` — a broken invariant, i.e. a bug in tropdeg.  It is never caught and
  never turned into a fallback; the CLI prints one "please report" line with the command
  line, exits with status 1, and shows the traceback with ``--debug``.
* :class:`CapacityLimit` — an input is correct but exceeds what a fast path can represent
  (int64 ranges, overflow bounds of the batched engine).  It is the *only* failure that falls
  back to a slower exact path, and the fallback is recorded with its reason and reported
  (:attr:`tropdeg.engine.problem.IntersectionCount.fallback`).  It never reaches a user: if no
  path is left, it becomes an :class:`InternalError`.
"""

from __future__ import annotations


class InternalError(Exception):
    """A broken invariant: a bug in tropdeg, never the user's fault and never caught."""


class CapacityLimit(Exception):
    """A correct input that a fast path cannot represent (e.g. int64 range); the caller may
    fall back to an exact path and must record why."""


class TropdegError(Exception):
    """Base class for errors caused by input or environment, not by a bug in tropdeg."""

    exit_code = 2


class ConfigError(TropdegError):
    """A distortion configuration is malformed or degenerate."""


class ModelError(TropdegError):
    """A model (built-in name or user ideal file) is unknown or malformed."""


class FanError(TropdegError):
    """A fan is malformed, fails a consistency check, or cannot be parsed."""


class CacheError(TropdegError):
    """A cached file is missing, corrupted, truncated or of an unknown format."""


class ToolError(TropdegError):
    """An external tool (gfan, polymake, Macaulay2, ...) is missing or failed."""


class DimensionError(TropdegError):
    """The distortion variety has smaller dimension than dim X + r."""


class OutputError(TropdegError):
    """An output file named by the user cannot be written (missing folder, a folder, ...)."""


class CertificateError(TropdegError):
    """A certificate is malformed, or one of its terms does not verify (exit status 1)."""

    exit_code = 1


class MethodError(TropdegError):
    """A method does not apply to the given input, or two methods disagree."""


class SolverError(TropdegError):
    """A minimal solver's input (point pairs, template file) is invalid or tampered with."""


class ExperimentError(TropdegError):
    """An experiment request is malformed (scenario, run count, results file, scheduler)."""
