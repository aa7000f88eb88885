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
CPU second of this process (one core) for each model and their ratio: the best and
the median of ``--rounds`` rounds of ``--seconds`` each, the two models alternating,
so that a shared machine's slow minutes show as the spread between them.

Run: .venv/bin/python benchmarks/bench_models.py [--seconds S] [--rounds R]
"""

import argparse
import statistics
import time

from spall_estimator.config import load_config
from spall_estimator.simulation.simulator import BearingSimulator


def simulator(model: str) -> BearingSimulator:
    cfg = load_config()
    sim = BearingSimulator(cfg.bearing, 2e-3, cfg.shaft_speed, cfg.radial_load, model=model)
    sim.read(4096)  # compile (or load the cache) and settle outside the timing
    return sim


def real_time_factor(sim: BearingSimulator, seconds: float) -> float:
    """Return simulated seconds per CPU second over ``seconds`` of stream, 1024-sample frames."""
    n_frames = max(1, int(seconds * sim.sample_rate) // 1024)
    start = time.process_time()
    for _ in sim.frames(1024, n_frames):
        pass
    return n_frames * 1024 / sim.sample_rate / (time.process_time() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=1.0,
                        help='simulated seconds per model and round (default 1)')
    parser.add_argument('--rounds', type=int, default=10,
                        help='rounds, the models alternating (default 10)')
    args = parser.parse_args()
    sims = {name: simulator(name) for name in ('general', 'reduced')}
    factors: dict[str, list[float]] = {name: [] for name in sims}
    for _ in range(max(1, args.rounds)):
        for name, sim in sims.items():
            factors[name].append(real_time_factor(sim, args.seconds))
    best = {name: max(f) for name, f in factors.items()}
    median = {name: statistics.median(f) for name, f in factors.items()}
    fine = sims['general'].fine_fraction
    print(f'general model: best {best["general"]:6.1f} x, median {median["general"]:6.1f} x '
          f'real time (fine steps on {100 * fine:.1f}% of the time)')
    print(f'reduced model: best {best["reduced"]:6.1f} x, median {median["reduced"]:6.1f} x '
          'real time')
    print(f'ratio reduced/general (medians): {median["reduced"] / median["general"]:.1f}')
    print(f'({args.rounds} rounds of {args.seconds:g} s each)')


if __name__ == '__main__':
    main()
