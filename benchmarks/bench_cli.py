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
Start-up time of the command line and the speed of reading recordings (issue 13).

Runs ``spall-estimator --help``, ``theory`` and ``bearing`` ``--runs`` times each, as
the installed console script and as ``python -m spall_estimator``, and prints the
median and the slowest wall time (goals: --help under 0.3 s, theory under 0.6 s).
Then writes ``--seconds`` of a 51.2 kHz signal as WAV (int16), CSV (time and one
channel), NPY and MAT, and prints how long :func:`read_recording` takes for each.

Run: .venv/bin/python benchmarks/bench_cli.py [--runs N] [--seconds S]
"""

import argparse
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import scipy.io
from scipy.io import wavfile
from spall_estimator.transport.recordings import read_recording

COMMANDS = (['--help'], ['theory', '--width', '0.002'], ['bearing'])


def _wall(argv: list[str], runs: int) -> tuple[float, float]:
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, check=True)
        times.append(time.perf_counter() - t)
    return statistics.median(times), max(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=10, help='runs of each command')
    parser.add_argument('--seconds', type=float, default=10.0, help='recording length [s]')
    args = parser.parse_args()
    script = Path(sys.prefix) / 'lib' / 'spall_estimator' / 'spall-estimator'
    ways = (('console script', [str(script)]),
            ('python -m', [sys.executable, '-m', 'spall_estimator']))
    print(f'{"command":<24}{"how":<16}{"median [s]":>11}{"slowest [s]":>12}')
    for cmd in COMMANDS:
        for how, prefix in ways:
            med, worst = _wall(prefix + cmd, args.runs)
            print(f'{" ".join(cmd):<24}{how:<16}{med:>11.3f}{worst:>12.3f}')
    base = _wall([sys.executable, '-c', 'pass'], args.runs)
    print(f'{"(python -c pass)":<24}{"":<16}{base[0]:>11.3f}{base[1]:>12.3f}')
    fs = 51200
    rng = np.random.default_rng(0)
    x = rng.standard_normal(int(args.seconds * fs))
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        wavfile.write(root / 'x.wav', fs, np.round(x * 3000).astype(np.int16))
        np.savetxt(root / 'x.csv', np.column_stack([np.arange(x.size) / fs, x]),
                   delimiter=',', header='time,accel', comments='', fmt='%.9g')
        np.save(root / 'x.npy', x)
        scipy.io.savemat(root / 'x.mat', {'X_DE_time': x[:, None]})
        print(f'\nreading {args.seconds:g} s at {fs} Hz ({x.size} samples):')
        for name, kwargs in (('x.wav', {}), ('x.csv', {}), ('x.npy', {'sample_rate': fs}),
                             ('x.mat', {'sample_rate': fs})):
            t = time.perf_counter()
            rec = read_recording(root / name, **kwargs)
            dt = time.perf_counter() - t
            size = (root / name).stat().st_size / 1e6
            print(f'  {name:<6} {size:7.1f} MB  {dt:6.3f} s  ({args.seconds / dt:6.0f} x real '
                  f'time), {rec.samples.size} samples')


if __name__ == '__main__':
    main()
