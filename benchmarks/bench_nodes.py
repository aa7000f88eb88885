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
The two nodes at real time (issue 6; also the long run of issue 8 with --seconds 600).

Starts the installed simulator (real time, 51200 Hz, 1024-sample frames) and estimator
on the Table 1 bearing, listens to ``accel`` and ``/diagnostics``, and prints: the frame
rate the simulator achieved against the nominal 50 Hz, the seq gaps seen by the
estimator, the end-to-end latency of a frame (receive time minus the stamp of its last
sample), the CPU share of each node (from /proc), and the estimator's RSS at start and
end with its slope.

``--speed-drift F`` gives the simulator a slow random speed drift of relative std F, which
its joint_states follow.

``--noise-std S`` sets the simulator's white noise (m/s^2; 4.0 is an impact-to-noise ratio of
about 3 for its 2 mm spall: issue 16's noisy bearing, tracker and ensemble running).

Run: .venv/bin/python benchmarks/bench_nodes.py [--seconds 60] [--noise-std S] [--speed-drift F]
(source scripts/ros_env.sh first, or let the script pick a domain: it sets
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a domain of its own.)
"""

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
from proc_stats import cpu_seconds, rss_mb

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))

REPO = Path(__file__).resolve().parent.parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0)
    parser.add_argument('--noise-std', type=float, default=0.0,
                        help="the simulator's white noise std [m/s^2] (default none)")
    parser.add_argument('--speed-drift', type=float, default=0.0,
                        help="the simulator's sensor.speed_drift [1] (default none): the "
                        'speed in joint_states then changes with every message')
    args = parser.parse_args()
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64MultiArray

    lib = Path(sys.prefix) / 'lib' / 'spall_estimator'
    params = ['--ros-args', '--params-file', str(REPO / 'config' / 'table1.yaml')]
    est = subprocess.Popen([str(lib / 'estimator'), *params], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    time.sleep(1.0)
    sim = subprocess.Popen([str(lib / 'simulator'), *params, '-p', f'noise.std:={args.noise_std}',
                            '-p', f'sensor.speed_drift:={args.speed_drift}'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('bench_nodes')
    lat, seqs = [], []
    diag = {}

    def on_frame(msg):
        now = time.time_ns()
        n = len(msg.data) - 4
        end_ns = int(msg.data[0]) * 1_000_000_000 + int(msg.data[1]) + int(n / msg.data[2] * 1e9)
        lat.append((now - end_ns) * 1e-6)
        seqs.append(int(msg.data[3]))

    def on_diag(msg):
        for st in msg.status:
            diag[st.name] = {kv.key: kv.value for kv in st.values}

    node.create_subscription(Float64MultiArray, 'accel', on_frame,
                             QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE))
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    while not seqs:
        rclpy.spin_once(node, timeout_sec=0.1)
    t0 = time.monotonic()
    cpu0 = {p.pid: cpu_seconds(p.pid) for p in (sim, est)}
    rss = [(0.0, rss_mb(est.pid))]
    n0 = len(seqs)
    next_rss = 10.0
    while time.monotonic() - t0 < args.seconds:
        rclpy.spin_once(node, timeout_sec=0.05)
        if time.monotonic() - t0 >= next_rss:
            rss.append((time.monotonic() - t0, rss_mb(est.pid)))
            next_rss += 10.0
    elapsed = time.monotonic() - t0
    cpu = {p.pid: (cpu_seconds(p.pid) - cpu0[p.pid]) / elapsed for p in (sim, est)}
    frames = len(seqs) - n0
    for p in (sim, est):
        p.send_signal(signal.SIGINT)
    codes = [p.wait(timeout=30) for p in (sim, est)]
    node.destroy_node()
    rclpy.try_shutdown()
    stream = diag.get('spall_estimator: Input stream', {})
    estimate = diag.get('spall_estimator: Spall estimate', {})
    lat = np.array(lat[n0:])
    t, r = np.array(rss).T
    slope = np.polyfit(t, r, 1)[0] * 60.0 if len(t) > 2 else float('nan')
    print(f'{elapsed:.1f} s at real time: {frames} frames, {frames / elapsed:.2f} frames/s '
          f'(nominal {51200 / 1024:.2f}); gaps seen by this listener: '
          f'{int(np.sum(np.diff(seqs) != 1))}')
    print(f"estimator: dropped frames (seq gaps) {stream.get('Dropped frames (seq gaps)')}, "
          f"frames {stream.get('Frames received')}, width {estimate.get('Spall width (mm)')} "
          f"mm from {estimate.get('Passages')} passages, basis {estimate.get('Estimate basis')}, "
          f"flags [{estimate.get('Flags')}]")
    print(f'latency stamp-of-last-sample to receipt: median {np.median(lat):.2f} ms, '
          f'p99 {np.percentile(lat, 99):.2f} ms, max {lat.max():.2f} ms')
    print(f'CPU share of one core: simulator {100 * cpu[sim.pid]:.1f}%, estimator '
          f'{100 * cpu[est.pid]:.1f}%')
    print(f'estimator RSS {r[0]:.1f} MB at start, {r[-1]:.1f} MB at the end, slope '
          f'{slope:+.3f} MB/min; exit codes {codes}')


if __name__ == '__main__':
    main()
