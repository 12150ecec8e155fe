#!/usr/bin/env bash
# Set up everything the tests need (Debian packages included), lint, type-check, and run the
# whole test suite.  Every tool-marked test must run: a missing tool is an error.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh --test
.venv/bin/ruff check tropdeg tests scripts benchmarks
.venv/bin/ruff format --check tropdeg tests scripts benchmarks
.venv/bin/mypy
TROPDEG_REQUIRE_TOOLS=1 .venv/bin/python -m pytest "$@"
