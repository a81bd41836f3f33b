#!/usr/bin/env bash
# Install everything (scripts/install.sh) and run the lint and the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
.venv/bin/ruff check .
# Two workers (PYTEST_WORKERS to change; 0 runs in this process): the suite is mostly single-threaded
# and the machine has two cores (9.9 -> 6.3 min here). Tests of one module share a worker (their
# module fixtures are built once).
exec .venv/bin/python -m pytest -q -n "${PYTEST_WORKERS:-2}" --dist loadscope "$@"
