#!/usr/bin/env bash
# Set up .venv (scripts/setup.sh), then run the main job: the node set live
# (simulator -> envelope analysis -> diagnosis), printing what it detects.
# Extra arguments go to `bearing-monitor demo` (e.g. --fault inner_race).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
exec .venv/bin/bearing-monitor demo "$@"
