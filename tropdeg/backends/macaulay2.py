"""Runner for Macaulay2 (Grayson–Stillman): write a script, run ``M2 --script``, parse a line.

Every call has one shape: the caller serializes its input into a self-contained M2 script that
prints its answer on a *marked* line (``<MARKER> key=value key=value ...``); :func:`run_script`
runs it and :func:`parse_marked` reads the line back.  The binary is located once
(:func:`find_m2`): the environment variable ``TROPDEG_M2`` first, then ``M2`` on ``PATH``.

Failures raise :class:`~tropdeg.errors.ToolError` with a one-line message: a missing binary
names the install route, a failed script shows the command and the first ``error:`` line of
M2's stderr, a timeout names the limit.  On a timeout or a KeyboardInterrupt the whole process
group of M2 is killed before the error propagates.

``M2 --script FILE`` implies ``--stop --no-debug --silent -q``: no init files are read, and
the first error ends M2 with a nonzero exit code instead of entering the debugger.
"""

from __future__ import annotations

from tropdeg.backends import process

__all__ = [
    "INSTALL_HINT",
    "M2Run",
    "clear_cache",
    "engine_name",
    "find_m2",
    "parse_marked",
    "run_script",
    "version",
]

INSTALL_HINT = (
    "install it with 'apt-get install macaulay2' (Debian/Ubuntu; see macaulay2.com for other "
    "systems), or set TROPDEG_M2 to the M2 binary"
)

_TOOL = process.Tool("Macaulay2", "TROPDEG_M2", "M2", INSTALL_HINT, on_path_name="Macaulay2 (M2)")
_version: str | None = None


def find_m2(refresh: bool = False) -> str:
    """Path of the ``M2`` binary (cached); raises :class:`ToolError` with the install hint."""
    return _TOOL.path(refresh)


def clear_cache() -> None:
    """Forget the located binary and its version (after changing TROPDEG_M2 or PATH)."""
    global _version
    _TOOL.clear()
    _version = None


M2Run = process.Completed
"""One M2 run: command, script, stdout, stderr and wall-clock seconds."""


def run_script(script: str, timeout: float | None = None, name: str = "tropdeg") -> M2Run:
    """Run ``M2 --script FILE`` on ``script`` (written to a temporary file) and return the run.

    Raises a one-line :class:`ToolError` on a nonzero exit (with the command and M2's first
    error line) or after ``timeout`` seconds.  A KeyboardInterrupt kills M2 and propagates.
    """
    return process.run_script(
        _TOOL,
        script,
        name=name,
        suffix=".m2",
        timeout=timeout,
        error_line=process.first_line_with("error:"),
    )


def parse_marked(run: M2Run, marker: str) -> dict[str, str]:
    """The ``key=value`` fields of the last stdout line that starts with ``marker``."""
    return process.parse_marked(run.stdout, marker, run.command_line)


def version() -> str:
    """Macaulay2's version string, e.g. ``1.21`` (cached)."""
    global _version
    if _version is None:
        run = run_script(
            'print("TROPDEG_VERSION v=" | version#"VERSION");\n', timeout=60, name="version"
        )
        _version = parse_marked(run, "TROPDEG_VERSION")["v"]
    return _version


def engine_name() -> str:
    """``"Macaulay2 <version>"``, recorded with every result computed by M2."""
    return f"Macaulay2 {version()}"
