#!/usr/bin/env bash
# Install everything (scripts/install.sh), then run a whole simulated mission: a center and four
# simulated robots as separate processes over Zenoh on loopback, in a generated medium apartment.
# Extra arguments go to `asyncscan run` (e.g. --lockstep, --seed 3, --scene-size large).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install.sh
exec .venv/bin/asyncscan run "$@"
