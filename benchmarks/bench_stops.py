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
Stops at any moment, with both cores busy (issue 14): SIGINT and SIGTERM, hundreds of times.

Starts the installed estimator serving ``--bearings`` bearings (or the simulator), waits
a random time (0 to ``--max-delay`` s: the stop lands during the imports, the start, the
warm-up or the run), sends SIGINT or SIGTERM in turn, and records how long the process
took to exit, its exit code and whether it printed a traceback. ``--burners`` busy loops
keep the cores loaded. Prints the counts and the slowest exits; the goal is every exit
within 2 s with code 0 and nothing left running.

Run: .venv/bin/python benchmarks/bench_stops.py [--runs 200] [--bearings 4] [--burners 2]
     [--node estimator|simulator]
"""

import argparse
import os
from pathlib import Path
import random
import signal
import subprocess
import sys
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 101))

REPO = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=200)
    parser.add_argument('--bearings', type=int, default=4)
    parser.add_argument('--burners', type=int, default=2, help='busy loops beside it')
    parser.add_argument('--max-delay', type=float, default=8.0, help='latest stop [s]')
    parser.add_argument('--node', choices=('estimator', 'simulator'), default='estimator')
    parser.add_argument('--seed', type=int, default=1)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    lib = Path(sys.prefix) / 'lib' / 'spall_estimator'
    cmd = [str(lib / args.node), '--ros-args', '--params-file',
           str(REPO / 'config' / 'table1.yaml')]
    if args.node == 'estimator' and args.bearings > 0:
        cmd += ['-p', f"bearings:=[{', '.join(f'b{k}' for k in range(args.bearings))}]"]
    burners = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
               for _ in range(args.burners)]
    results = []
    try:
        for run in range(args.runs):
            sig = signal.SIGINT if run % 2 == 0 else signal.SIGTERM
            delay = rng.uniform(0.0, args.max_delay)
            proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                    text=True)
            time.sleep(delay)
            t = time.monotonic()
            proc.send_signal(sig)
            try:
                code = proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
                code = 'hung'
            took = time.monotonic() - t
            err = proc.stderr.read()
            results.append((run, sig.name, delay, took, code, 'Traceback' in err,
                            err.strip().splitlines()[-1] if err.strip() else ''))
    finally:
        for b in burners:
            b.kill()
    slow = [r for r in results if r[3] > 2.0]
    bad = [r for r in results if r[4] != 0 or r[5]]
    took = sorted(r[3] for r in results)
    print(f'{args.node} ({args.bearings} bearings), {len(results)} stops, {args.burners} busy '
          f'loops: exit times median {took[len(took) // 2]:.2f} s, slowest {took[-1]:.2f} s; '
          f'{len(slow)} over 2 s; {len(bad)} with an exit code other than 0 or a traceback')
    for r in sorted(results, key=lambda r: -r[3])[:5]:
        print(f'  run {r[0]}: {r[1]} after {r[2]:.2f} s: exit {r[4]} in {r[3]:.2f} s'
              + (f'; stderr: {r[6]}' if r[6] else ''))
    for r in bad[:10]:
        print(f'  bad run {r[0]}: {r[1]} after {r[2]:.2f} s: exit {r[4]}; {r[6]}')


if __name__ == '__main__':
    main()
