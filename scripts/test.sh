#!/usr/bin/env bash
# Set up .venv (scripts/setup.sh), lint (ruff), type-check (mypy) and run the whole test
# suite; extra arguments go to pytest (e.g. -m "not ros" for the pure tier alone).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
# lint and types first (configs: ruff.toml, mypy.ini): a style or type error fails the run
.venv/bin/ruff check .
.venv/bin/mypy
exec .venv/bin/python -m pytest "$@"
