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

Serialisation (the policy of :mod:`tropdeg.backends`): a script is M2 code that tropdeg
writes, and no user string is pasted into it.  Polynomials go through :func:`polynomials`
(strict parsing, integer coefficients, variables renamed ``x0, x1, ...`` or another name list
of tropdeg's own, checked by :func:`ring_names`); the only free text allowed is a comment
made by :func:`comment`, which keeps printable ASCII other than ``-`` and ``*`` and writes
every other character as ``\\uXXXX``, so a comment can never end its line or a block comment.
The script file's name is tropdeg's own (:func:`tropdeg.backends.process.run_script`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from fractions import Fraction

from tropdeg.backends import polytext, process
from tropdeg.errors import ToolError

__all__ = [
    "INSTALL_HINT",
    "M2Run",
    "clear_cache",
    "comment",
    "engine_name",
    "find_m2",
    "parse_marked",
    "polynomials",
    "ring_names",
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


# --------------------------------------------------------------------------- serialization

_NAME = re.compile(r"[a-z][a-z0-9_]{0,15}")
_SAFE_COMMENT = re.compile(r"[A-Za-z0-9 _=,;:.()\[\]{}+/^'#<>|!?@%&$~]")


def ring_names(names: Sequence[str]) -> tuple[str, ...]:
    """``names`` if every one is a short lower-case identifier of tropdeg's (``x0``, ``t1``,
    ``w``), distinct; anything else raises :class:`ToolError` (it would be a user's name)."""
    out = tuple(names)
    if len(set(out)) != len(out) or not all(_NAME.fullmatch(v) for v in out):
        raise ToolError("refusing to send variable names to Macaulay2 that are not tropdeg's")
    return out


def comment(text: str) -> str:
    """A one-line M2 comment ``-- text``: printable ASCII kept, except ``-`` and ``*`` (which
    could open or close a block comment), everything else (newlines included) as ``\\uXXXX``."""
    body = "".join(ch if _SAFE_COMMENT.fullmatch(ch) else f"\\u{ord(ch):04x}" for ch in str(text))
    return f"-- {body}"


def polynomials(
    polys: Sequence[Mapping[tuple[int, ...], Fraction | int]], names: Sequence[str]
) -> list[str]:
    """Each polynomial ``{exponents: coefficient}`` as M2 text in ``names``, scaled to
    integer coefficients (the ideal does not change)."""
    checked = ring_names(names)
    for p in polys:
        if any(len(m) != len(checked) or min(m, default=0) < 0 for m in p):
            raise ToolError("refusing to send to Macaulay2 a monomial of the wrong length")
    return [polytext.to_text(polytext.integer_terms(p), checked) for p in polys]


def parse_polynomials(
    equations: Sequence[str], variables: Sequence[str], names: Sequence[str]
) -> list[str]:
    """``equations`` in ``variables`` (user text) as M2 text in ``names``: parsed strictly by
    :mod:`tropdeg.backends.polytext`, then :func:`polynomials`; refuses anything else."""
    polys = []
    for k, eq in enumerate(equations):
        try:
            polys.append(polytext.parse(eq, variables))
        except polytext.PolynomialError as exc:
            raise ToolError(f"refusing to send equation {k + 1} to Macaulay2: it {exc}") from None
    return polynomials(polys, names)
