#!/usr/bin/env bash
# The main job on a fresh clone: set up, then compute deg E_[u] for Table 1's u from the
# cached fan (no gfan needed).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
.venv/bin/tropdeg degree --model E --u examples/table1_u.json
