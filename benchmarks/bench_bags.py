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
Speed of writing and reading acceleration bags (issue 4).

Writes ``--seconds`` of 51200 Hz frames (1024 samples each, plus 20 Hz joint states)
into an MCAP bag and reads it back with the project's reader, and prints both as
multiples of real time (goal: at least 50 x each).

Run: .venv/bin/python benchmarks/bench_bags.py [--seconds S]
"""

import argparse
from pathlib import Path
import tempfile
import time

import numpy as np
from spall_estimator.transport import bags
from spall_estimator.transport import frames as ff


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='stream length [s]')
    parser.add_argument('--storage', choices=bags.STORAGES, default='mcap')
    args = parser.parse_args()
    fs, n = 51200.0, 1024
    count = int(args.seconds * fs / n)
    block = np.random.default_rng(0).normal(size=n)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'bench'
        start = time.perf_counter()
        with bags.BagWriter(path, storage=args.storage) as writer:
            next_speed = 0
            for k in range(count):
                t_ns = int(round(k * n / fs * 1e9))
                sec, nsec = ff.split_stamp(t_ns)
                writer.write_frame(ff.AccelFrame(sec, nsec, fs, k, block))
                while next_speed <= t_ns:
                    writer.write_speed(next_speed, 20.0)
                    next_speed += 50_000_000
        write_s = time.perf_counter() - start
        size = sum(p.stat().st_size for p in path.iterdir())
        start = time.perf_counter()
        frames = sum(isinstance(i, ff.AccelFrame) for i in bags.BagReader(path).items())
        read_s = time.perf_counter() - start
    assert frames == count
    stream = count * n / fs
    print(f'{stream:.1f} s of 51200 Hz acceleration, {count} frames, {size / 1e6:.1f} MB '
          f'({args.storage})')
    print(f'write: {stream / write_s:8.1f} x real time ({write_s:.2f} s)')
    print(f'read:  {stream / read_s:8.1f} x real time ({read_s:.2f} s)')


if __name__ == '__main__':
    main()
