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

import os
import re
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from tropdeg.errors import ToolError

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

_found: str | None = None
_version: str | None = None


def find_m2(refresh: bool = False) -> str:
    """Path of the ``M2`` binary (cached); raises :class:`ToolError` with the install hint."""
    global _found
    if _found is not None and not refresh:
        return _found
    env = os.environ.get("TROPDEG_M2")
    if env:
        path = shutil.which(env)
        if path is None:
            raise ToolError(
                f"Macaulay2 not found: TROPDEG_M2={env} is not an executable; {INSTALL_HINT}"
            )
    else:
        path = shutil.which("M2")
        if path is None:
            raise ToolError(f"Macaulay2 (M2) not found on PATH; {INSTALL_HINT}")
    _found = path
    return path


def clear_cache() -> None:
    """Forget the located binary and its version (after changing TROPDEG_M2 or PATH)."""
    global _found, _version
    _found = None
    _version = None


@dataclass(frozen=True)
class M2Run:
    """One M2 invocation: the command line, the script, stdout, stderr and wall-clock seconds."""

    command: tuple[str, ...]
    script: str
    stdout: str
    stderr: str
    seconds: float

    @property
    def command_line(self) -> str:
        return " ".join(self.command)


def _kill(proc: subprocess.Popen[str]) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        proc.kill()
    proc.wait()


def _first_error(stderr: str, stdout: str) -> str:
    """The most telling line of a failed run: the first ``error:`` line, else the first line."""
    lines = [ln.strip() for ln in (stderr + "\n" + stdout).splitlines() if ln.strip()]
    for ln in lines:
        if "error:" in ln:
            return ln[ln.index("error:") :]
    return lines[0] if lines else "(no output)"


def run_script(script: str, timeout: float | None = None, name: str = "tropdeg") -> M2Run:
    """Run ``M2 --script FILE`` on ``script`` (written to a temporary file) and return the run.

    Raises a one-line :class:`ToolError` on a nonzero exit (with the command and M2's first
    error line) or after ``timeout`` seconds.  A KeyboardInterrupt kills M2 and propagates.
    """
    binary = find_m2()
    with tempfile.TemporaryDirectory(prefix="tropdeg-m2-") as tmp:
        path = Path(tmp) / f"{name}.m2"
        path.write_text(script, encoding="utf-8")
        cmd = (binary, "--script", str(path))
        start = time.monotonic()
        try:
            proc = subprocess.Popen(
                cmd,
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                start_new_session=True,
                cwd=tmp,
            )
        except OSError as exc:
            raise ToolError(f"cannot start {binary}: {exc.strerror}; {INSTALL_HINT}") from None
        chunks: dict[str, str] = {}

        def pump(key: str) -> None:
            stream = proc.stdout if key == "out" else proc.stderr
            assert stream is not None
            chunks[key] = stream.read()

        threads = [threading.Thread(target=pump, args=(k,), daemon=True) for k in ("out", "err")]
        for t in threads:
            t.start()
        shown = f"M2 --script {name}.m2"
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            _kill(proc)
            raise ToolError(f"'{shown}' timed out after {timeout} s") from None
        except KeyboardInterrupt:
            _kill(proc)
            raise
        for t in threads:
            t.join()
        seconds = time.monotonic() - start
    out, err = chunks.get("out", ""), chunks.get("err", "")
    if proc.returncode != 0:
        raise ToolError(
            f"'{shown}' failed with exit code {proc.returncode}: {_first_error(err, out)}"
        )
    return M2Run(cmd, script, out, err, seconds)


_FIELD = re.compile(r"(\w+)=(\S+)")


def parse_marked(run: M2Run, marker: str) -> dict[str, str]:
    """The ``key=value`` fields of the last stdout line that starts with ``marker``."""
    lines = [ln.strip() for ln in run.stdout.splitlines() if ln.strip().startswith(marker)]
    if not lines:
        tail = run.stdout.strip().splitlines()[-1:] or ["(empty)"]
        raise ToolError(
            f"'{run.command_line}' printed no {marker} line; last stdout line: {tail[0][:200]}"
        )
    return dict(_FIELD.findall(lines[-1][len(marker) :]))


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
