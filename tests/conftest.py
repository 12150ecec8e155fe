"""Shared fixtures; tests that need an external tool are skipped when it is missing.

In CI every tool is installed (see .ci/run), so every marked test really runs there; set
TROPDEG_REQUIRE_TOOLS=1 to make a missing tool an error instead of a skip.
"""

from __future__ import annotations

import importlib.util
import os
import shutil

import pytest

from tropdeg.engine import native
from tropdeg.solvers import native as solver_native

TOOLS = {
    "gfan": lambda: shutil.which(os.environ.get("TROPDEG_GFAN", "gfan")) is not None,
    "polymake": lambda: shutil.which("polymake") is not None,
    "macaulay2": lambda: shutil.which(os.environ.get("TROPDEG_M2", "M2")) is not None,
    "normaliz": lambda: importlib.util.find_spec("PyNormaliz") is not None,
    "kernels": lambda: native.library() is not None,
    "solver_kernels": lambda: solver_native.library() is not None,
}


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    require = os.environ.get("TROPDEG_REQUIRE_TOOLS") == "1"
    available = {name: check() for name, check in TOOLS.items()}
    for item in items:
        for name, ok in available.items():
            if name in item.keywords and not ok:
                if require:
                    raise pytest.UsageError(
                        f"TROPDEG_REQUIRE_TOOLS=1 but {name} is not installed ({item.nodeid})"
                    )
                else:
                    item.add_marker(pytest.mark.skip(reason=f"{name} is not installed"))


@pytest.fixture
def user_cache(tmp_path, monkeypatch):
    """An empty user cache directory (TROPDEG_CACHE_DIR)."""
    path = tmp_path / "cache"
    monkeypatch.setenv("TROPDEG_CACHE_DIR", str(path))
    return path
