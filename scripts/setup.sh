#!/usr/bin/env bash
# Create (or bring up to date) the virtual environment .venv at the repository root and
# install the package into it, editable. Idempotent: a second run with unchanged
# requirements only checks a stamp. Needs nothing but Python 3 (3.10 or newer).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
python="${PYTHON:-python3}"
venv="$root/.venv"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating $venv"
  "$python" -m venv "$venv"
fi
log="$venv/.setup.log"
pip_install() {
  if ! "$venv/bin/python" -m pip install --disable-pip-version-check "$@" >"$log" 2>&1; then
    grep -v '^WARNING: Location' "$log" | tail -n 20 >&2
    echo "setup: pip install $* failed (full log: $log)" >&2
    exit 1
  fi
}
stamp="$venv/.spall_estimator-requirements"
want="$(cat requirements.txt requirements-dev.txt setup.py setup.cfg package.xml | sha256sum)"
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "setup: installing the pinned requirements into $venv"
  pip_install -r requirements-dev.txt
  pip_install --no-deps --no-build-isolation -e .
  "$venv/bin/python" -c "import rclpy, numba, rosbags, scipy, spall_estimator" \
    || { echo "setup: the environment is incomplete" >&2; exit 1; }
  # the develop install puts executables under lib/spall_estimator as ROS does; put the
  # command line on PATH too
  ln -sf ../lib/spall_estimator/spall-estimator "$venv/bin/spall-estimator"
  echo "$want" > "$stamp"
fi
# compile the numerical kernels now (numba caches them beside the sources, about a minute
# the first time, seconds after): a node's first start then does not wait for the compiler
"$venv/bin/python" - <<'PY' || { echo "setup: compiling the numerical kernels failed" >&2; exit 1; }
from spall_estimator.config import load_config
from spall_estimator.estimation.estimator import SpallEstimator
from spall_estimator.simulation.simulator import BearingSimulator

cfg = load_config()
sim = BearingSimulator(cfg.bearing, 2e-3, cfg.shaft_speed, cfg.radial_load)
est = SpallEstimator(cfg.bearing, sim.sample_rate, cfg.radial_load)
for frame in sim.frames(1024, 8):
    est.process(frame.samples, frame.t0, frame.shaft_hz)
est.estimate()
PY
