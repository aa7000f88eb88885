#!/usr/bin/env bash
# The README's test command: set up .venv (idempotent) and run the whole test suite.
# Extra arguments go to pytest, for example: scripts/test.sh -k closed_form
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
# shellcheck source=scripts/ros_env.sh
source "$root/scripts/ros_env.sh"
cd "$root"
exec "$root/.venv/bin/python" -m pytest -ra "$@"
