#!/usr/bin/env bash
# The README's main command: set up .venv (idempotent) and run the main job on the embedded
# default, the Table 1 bearing.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
# shellcheck source=scripts/ros_env.sh
source "$root/scripts/ros_env.sh"
cd "$root"
exec "$root/.venv/bin/spall-estimator" demo "$@"
