# Copyright 2026 spall_estimator maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Real-time factor of the two simulation models (issue 3).

Table 1 bearing, 20 rps, a 2 mm spall, 51200 Hz output, the converged default step
(fine step 0.61 us near the spall, 4.9 us elsewhere). Prints simulated seconds per
CPU second of this process (one core) for each model and their ratio.

Run: .venv/bin/python benchmarks/bench_models.py [--seconds S]
"""

import argparse
import time

from spall_estimator.config import load_config
from spall_estimator.simulation.simulator import BearingSimulator


def real_time_factor(model: str, seconds: float) -> tuple[float, float]:
    cfg = load_config()
    sim = BearingSimulator(cfg.bearing, 2e-3, cfg.shaft_speed, cfg.radial_load, model=model)
    sim.read(4096)  # compile (or load the cache) and settle outside the timing
    n = int(seconds * sim.sample_rate)
    start = time.process_time()
    for _ in sim.frames(1024, n // 1024):
        pass
    cpu = time.process_time() - start
    return (n // 1024) * 1024 / sim.sample_rate / cpu, sim.fine_fraction


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0,
                        help='simulated seconds per model (default 10)')
    args = parser.parse_args()
    general, fine = real_time_factor('general', args.seconds)
    reduced, _ = real_time_factor('reduced', args.seconds)
    print(f'general model: {general:8.1f} x real time (fine steps on {100 * fine:.1f}% '
          'of the time)')
    print(f'reduced model: {reduced:8.1f} x real time')
    print(f'ratio reduced/general: {reduced / general:.1f}')


if __name__ == '__main__':
    main()
