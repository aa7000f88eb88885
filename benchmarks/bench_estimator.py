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
Speed of the estimator core (issue 5).

Offline: the whole stream in blocks of 32768 samples, as ``spall-estimator estimate``
feeds it (goal: 500 x real time). Online: the time to process one 1024-sample frame,
median and 99th percentile, as the node feeds it (goal: median at most 2 ms).
Table 1 bearing, 20 rps, a 2 mm spall, 51200 Hz; one core.

The process asks for one BLAS thread first, as the estimate command and the nodes do
(:mod:`spall_estimator.blas_threads`; the environment's setting is kept).

Online here also counts the estimate the node computes whenever it may have changed, and
gives the mean cost as a share of one core. ``--noise-ratio R`` adds white noise of std the
impact peak over R (issue 16: the ensemble of aligned passages then carries the estimate).

Run: .venv/bin/python benchmarks/bench_estimator.py [--seconds S] [--repeat N] [--no-equalise]
     [--no-ensemble] [--noise-ratio R]
"""

import argparse
import time

from spall_estimator.blas_threads import use_one_blas_thread


def main() -> None:
    # one BLAS thread, as the estimate command and the nodes ask for before numpy loads:
    # OpenBLAS otherwise starts one a core, the idle ones spin after every small product and
    # CPU time counts them (20 s clean, 2026-12-18: 112-116 x real time with two, 207-222 x)
    use_one_blas_thread()
    import numpy as np
    from spall_estimator.config import load_config
    from spall_estimator.detection.ensemble import EnsembleSettings
    from spall_estimator.detection.equaliser import EqualiserSettings
    from spall_estimator.estimation.estimator import SpallEstimator
    from spall_estimator.simulation.simulator import BearingSimulator

    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--repeat', type=int, default=5, help='offline runs to take the median of')
    parser.add_argument('--no-equalise', action='store_true',
                        help="without the chain's blind equaliser (for comparison)")
    parser.add_argument('--no-ensemble', action='store_true',
                        help='without the ensemble of aligned passages (for comparison)')
    parser.add_argument('--noise-ratio', type=float, default=0.0, metavar='R',
                        help='add white noise of std the impact peak over R (default none)')
    args = parser.parse_args()
    eq = EqualiserSettings(enabled=not args.no_equalise)
    ens = EnsembleSettings(enabled=not args.no_ensemble)
    cfg = load_config()
    fs = 51200.0
    x = BearingSimulator(cfg.bearing, 2e-3, 20.0, cfg.radial_load).read(int(args.seconds * fs))
    if args.noise_ratio > 0:
        probe = SpallEstimator(cfg.bearing, fs, cfg.radial_load)
        probe.process(x, 0.0, 20.0)
        peak = float(np.median([np.abs(x[int(round(p.t_d * fs)) - 1:
                                         int(round(p.t_d * fs)) + 2]).max()
                                for p in probe.passes]))
        x = x + np.random.default_rng(1).normal(0.0, peak / args.noise_ratio, x.size)
    # warm the timing-model cache, as a running node has
    SpallEstimator(cfg.bearing, fs, cfg.radial_load, equaliser=eq).process(x[:8192], 0.0, 20.0)
    runs = []
    for _ in range(args.repeat):
        est = SpallEstimator(cfg.bearing, fs, cfg.radial_load, equaliser=eq, ensemble=ens)
        start = time.process_time()
        for k in range(0, len(x), 32768):
            est.process(x[k:k + 32768], k / fs, 20.0)
        e = est.estimate()
        runs.append(time.process_time() - start)
    est = SpallEstimator(cfg.bearing, fs, cfg.radial_load, equaliser=eq, ensemble=ens)
    times = []
    revision = -1
    for k in range(0, len(x) - 1023, 1024):
        t0 = time.perf_counter()
        est.process(x[k:k + 1024], k / fs, 20.0)
        if est.revision != revision:
            revision = est.revision
            est.estimate()
        times.append(time.perf_counter() - t0)
    times = np.array(times) * 1e3
    noise = f', noise at ratio {args.noise_ratio:g}' if args.noise_ratio > 0 else ''
    print(f'{args.seconds:g} s of 51200 Hz{noise}, {e.n_passes} passages ({e.basis}), width '
          f'{e.width * 1e3:.4f} mm, flags {" ".join(e.flags) or "none"}')
    factors = args.seconds / np.array(runs)
    print(f'offline: {np.median(factors):8.1f} x real time (median of {args.repeat} runs; '
          f'best {factors.max():.1f}, worst {factors.min():.1f})')
    print(f'online:  median {np.median(times):.3f} ms, 99th percentile '
          f'{np.percentile(times, 99):.3f} ms, max {times.max():.3f} ms per 1024-sample frame '
          f'(a frame lasts {1024 / fs * 1e3:.1f} ms); mean {times.mean():.3f} ms, '
          f'{100 * times.mean() / (1024 / fs * 1e3):.1f}% of a core')


if __name__ == '__main__':
    main()
