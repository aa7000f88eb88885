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
Ctrl-C on ``ros2 launch spall_estimator drivetrain.launch.py``, many times (issue 14).

Needs the real ``ros2`` on PATH with the package installed (an apt Jazzy install, or the
environment of ``../shared/tools/real-ros2/``); says so and exits otherwise. Each run
launches the drivetrain with ``--bearings`` simulated bearings (an estimator process and a
simulator per bearing), waits a random 1 to ``--max-delay`` s, sends SIGINT to the whole
process group (what a terminal's Ctrl-C does), and records whether launch exited within
``--timeout`` s, its exit code, and whether every process reported a clean finish.

Run: .venv/bin/python benchmarks/bench_launch_stops.py [--runs 30] [--bearings 2]
"""

import argparse
import os
import random
import shutil
import signal
import subprocess
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 101))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=30)
    parser.add_argument('--bearings', type=int, default=2)
    parser.add_argument('--max-delay', type=float, default=15.0)
    parser.add_argument('--timeout', type=float, default=15.0)
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    if shutil.which('ros2') is None:
        print('ros2 is not on PATH: nothing measured (source an install first)')
        return
    rng = random.Random(args.seed)
    names = ','.join(f'b{k}' for k in range(args.bearings))
    cmd = ['ros2', 'launch', 'spall_estimator', 'drivetrain.launch.py', f'bearings:={names}',
           'simulate:=true']
    rows = []
    for run in range(args.runs):
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                text=True, start_new_session=True)
        delay = rng.uniform(1.0, args.max_delay)
        time.sleep(delay)
        t = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=args.timeout)
            code = proc.returncode
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            out, _ = proc.communicate()
            code = 'hung'
        took = time.monotonic() - t
        clean = out.count('process has finished cleanly')
        died = out.count('process has died')
        rows.append((run, delay, took, code, clean, died))
    expected = args.bearings + 1
    bad = [r for r in rows if r[3] != 0 or r[4] != expected or r[5]]
    took = sorted(r[2] for r in rows)
    print(f'ros2 launch drivetrain ({args.bearings} bearings, {expected} processes), '
          f'{len(rows)} Ctrl-C: exit median {took[len(took) // 2]:.2f} s, slowest '
          f'{took[-1]:.2f} s; {len(bad)} not clean (a hang, a code other than 0, or a process '
          'that did not finish cleanly)')
    for r in bad[:10]:
        print(f'  run {r[0]}: Ctrl-C after {r[1]:.1f} s: launch {r[3]} in {r[2]:.2f} s, '
              f'{r[4]} clean, {r[5]} died')


if __name__ == '__main__':
    main()
