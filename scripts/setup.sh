#!/usr/bin/env bash
# Set up tropdeg in a virtual environment in the repository (.venv); idempotent.
#   scripts/setup.sh          the package and its core dependencies
#   scripts/setup.sh --test   also the test tools (pytest, ruff, mypy, PyNormaliz) and the
#                             Debian packages the tests use: gfan, macaulay2, polymake (and
#                             g++, which polymake needs to compile its C++ wrappers and which
#                             brings gcc for the engine's C kernels)
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ "${1:-}" == "--test" ]]; then
    need=()
    command -v gfan >/dev/null || need+=(gfan)
    command -v M2 >/dev/null || need+=(macaulay2)
    command -v polymake >/dev/null || need+=(polymake)
    command -v g++ >/dev/null || need+=(g++)
    command -v cc >/dev/null || need+=(gcc)
    if ((${#need[@]})); then
        echo "setup: installing Debian packages: ${need[*]}" >&2
        export DEBIAN_FRONTEND=noninteractive
        apt-get update -qq
        apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
    fi
fi
if [[ ! -x .venv/bin/python ]]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
if [[ "${1:-}" == "--test" ]]; then
    .venv/bin/python -m pip install -q -e '.[dev]'
else
    .venv/bin/python -m pip install -q -e .
fi
