"""Issue 11, item 7: SIGTERM and SIGINT leave no child process and no temporary file.

Each test starts a real ``tropdeg`` process (a subprocess) that runs Macaulay2 or gfan, waits
until the tool runs, signals the tropdeg process and checks that the tool, and anything the
tool spawned, is gone and that the temporary folder (``TMPDIR``) is empty.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

SIGNALS = [(signal.SIGTERM, 128 + signal.SIGTERM), (signal.SIGINT, 130)]


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(predicate, seconds: float = 60.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        found = predicate()
        if found:
            return found
        time.sleep(0.05)
    raise AssertionError("timed out waiting")


def _start(argv: list[str], tmp_path: Path, env: dict[str, str]) -> subprocess.Popen[str]:
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    return subprocess.Popen(
        argv,
        env={**os.environ, "TMPDIR": str(tmpdir), **env},
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _interrupt(proc: subprocess.Popen[str], sig: int, tool_pids: list[int]) -> int:
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    try:
        _wait_for(lambda: not any(_alive(p) for p in tool_pids), 10)
    except AssertionError:
        alive = [(p, Path(f"/proc/{p}/cmdline").read_bytes()) for p in tool_pids if _alive(p)]
        raise AssertionError(f"alive after the signal: {alive}; {proc.returncode}: {err}") from None
    return proc.returncode


@pytest.mark.macaulay2
@pytest.mark.parametrize("sig, status", SIGNALS, ids=["SIGTERM", "SIGINT"])
def test_a_signal_kills_macaulay2_and_removes_its_folder(tmp_path, sig, status):
    script = textwrap.dedent(
        """
        from tropdeg.backends import macaulay2
        macaulay2.run_script("while true do sleep 1;\\n", timeout=600, name="loop")
        """
    )
    proc = _start([sys.executable, "-c", script], tmp_path, {})
    m2 = _wait_for(lambda: _children(proc.pid))
    assert any(Path(tmp_path / "tmp").iterdir())  # the script's folder exists meanwhile
    code = _interrupt(proc, sig, m2)
    assert code == status or code == -sig
    assert not any(_alive(p) for p in m2)
    assert list((tmp_path / "tmp").iterdir()) == []


FAKE_GFAN = """#!/bin/sh
# a gfan that spawns a grandchild and never finishes
sleep 300 &
echo $! > "{pidfile}"
cat > /dev/null
wait
"""


@pytest.mark.parametrize("sig, status", SIGNALS, ids=["SIGTERM", "SIGINT"])
def test_a_signal_kills_gfan_and_what_it_spawned(tmp_path, sig, status):
    """The real CLI computing a user fan; gfan is a stand-in that spawns a grandchild."""
    pidfile = tmp_path / "grandchild.pid"
    fake = tmp_path / "gfan"
    fake.write_text(FAKE_GFAN.format(pidfile=pidfile))
    fake.chmod(0o755)
    model = tmp_path / "cubic.json"
    model.write_text(
        json.dumps(
            {
                "name": "twisted cubic",
                "variables": ["a", "b", "c", "d"],
                "equations": ["b^2 - a*c", "b*c - a*d", "c^2 - b*d"],
            }
        )
    )
    env = {"TROPDEG_GFAN": str(fake), "TROPDEG_CACHE_DIR": str(tmp_path / "cache")}
    argv = [sys.executable, "-m", "tropdeg", "fan", "--ideal", str(model), "--timeout", "600"]
    proc = _start(argv, tmp_path, env)
    gfan_pids = _wait_for(lambda: _children(proc.pid))
    grandchild = int(_wait_for(lambda: pidfile.exists() and pidfile.read_text().strip()))
    code = _interrupt(proc, sig, [*gfan_pids, grandchild])
    assert code == status, proc.stderr
    assert not _alive(grandchild) and not any(_alive(p) for p in gfan_pids)
    assert list((tmp_path / "tmp").iterdir()) == []
    cache = tmp_path / "cache" / "fans"
    assert not cache.exists() or list(cache.iterdir()) == []  # no temporary cache file


def test_a_timeout_kills_the_whole_group(tmp_path):
    """A run past its limit: a one-line error, and the tool's grandchild is gone too."""
    pidfile = tmp_path / "grandchild.pid"
    fake = tmp_path / "gfan"
    fake.write_text(FAKE_GFAN.format(pidfile=pidfile))
    fake.chmod(0o755)
    model = tmp_path / "cubic.json"
    model.write_text(
        json.dumps({"name": "c", "variables": ["a", "b", "c"], "equations": ["a*c - b^2"]})
    )
    env = {"TROPDEG_GFAN": str(fake), "TROPDEG_CACHE_DIR": str(tmp_path / "cache")}
    argv = [sys.executable, "-m", "tropdeg", "fan", "--ideal", str(model), "--timeout", "1"]
    proc = _start(argv, tmp_path, env)
    _, err = proc.communicate(timeout=60)
    errors = [ln for ln in err.splitlines() if ln.startswith("tropdeg:")]
    assert proc.returncode == 2 and len(errors) == 1 and "timed out after 1 s" in errors[0]
    assert not _alive(int(pidfile.read_text()))
