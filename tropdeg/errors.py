"""User-facing errors.

Every error that a user can cause (bad input, a missing external tool, a corrupted cache file)
is a :class:`TropdegError`.  Its message is one line that names the problem and the fix; the
CLI prints it without a traceback and exits non-zero.
"""

from __future__ import annotations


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
