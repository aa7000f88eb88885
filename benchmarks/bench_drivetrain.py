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
One estimator process serving N bearings at real time (issue 14): CPU, memory, drops.

Starts the installed estimator with ``bearings:=[b0, b1, ...]`` on the Table 1 bearing,
and from this process publishes, at real time, each bearing's ``/<name>/accel`` (51.2 kHz,
1024-sample frames, pre-simulated with the reduced model: spalls of 0, 1, 2 and 3 mm in
turn, or those of ``--widths``) and ``/<name>/joint_states`` (20 Hz). After ``--warm-up``
seconds it measures, over ``--seconds``, the estimator process's CPU (from /proc, as a
share of one core, and per bearing) and its RSS, then reads every bearing's diagnostics:
frames received, dropped frames (seq gaps) and the width.

``--noise-ratio R`` adds white noise to every stream, of std the 2 mm spall's impact peak
over R (issue 16: a noisy machine, where the impact tracker and the ensemble run).

Run: .venv/bin/python benchmarks/bench_drivetrain.py [--bearings 1,4,8] [--seconds 60]
     [--executor events|single_threaded] [--noise-ratio R] [--widths 0,1,2,3]
(it sets ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and a domain of its own.)
"""

import argparse
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import numpy as np
from proc_stats import cpu_seconds, rss_mb

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 101))

REPO = Path(__file__).resolve().parent.parent
FS, FRAME = 51200.0, 1024
WIDTHS = (0.0, 1e-3, 2e-3, 3e-3)


def streams(n_frames: int, noise_ratio: float = 0.0, widths: tuple[float, ...] = WIDTHS
            ) -> tuple[list[np.ndarray], float]:
    """Each bearing's frames (spall widths [m] in turn) and the noise std added [m/s^2]."""
    from spall_estimator.estimation.estimator import SpallEstimator
    from spall_estimator.physics.bearing import Bearing
    from spall_estimator.simulation.simulator import BearingSimulator
    b = Bearing()
    out = []
    for k, width in enumerate(widths):
        sim = BearingSimulator(b, width, 20.0, b.inner_ring_weight, model='reduced', seed=k)
        out.append(sim.read(n_frames * FRAME))
    std = 0.0
    if noise_ratio > 0:
        # the impact peak: a 2 mm stream's acceleration at its detected impacts
        probe = SpallEstimator(b, FS, b.inner_ring_weight)
        x = BearingSimulator(b, 2e-3, 20.0, b.inner_ring_weight, model='reduced',
                             seed=2).read(int(5 * FS))
        probe.process(x[:int(5 * FS)], 0.0, 20.0)
        peak = float(np.median([np.abs(x[int(round(p.t_d * FS)) - 1:
                                         int(round(p.t_d * FS)) + 2]).max()
                                for p in probe.passes]))
        std = peak / noise_ratio
        rng = np.random.default_rng(7)
        out = [x + rng.normal(0.0, std, x.size) for x in out]
    return [x.reshape(n_frames, FRAME) for x in out], std


def run(n: int, seconds: float, warm_up: float, executor: str, noise_ratio: float,
        widths: tuple[float, ...] = WIDTHS) -> dict:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from spall_estimator.nodes.common import frame_message
    from std_msgs.msg import Float64MultiArray

    names = [f'b{k}' for k in range(n)]
    n_frames = int((seconds + warm_up + 5.0) * FS / FRAME)
    data, std = streams(n_frames, noise_ratio, widths)
    lib = Path(sys.prefix) / 'lib' / 'spall_estimator'
    est = subprocess.Popen([str(lib / 'estimator'), '--ros-args', '--params-file',
                            str(REPO / 'config' / 'table1.yaml'), '-p',
                            f"bearings:=[{', '.join(names)}]", '-p', f'executor:={executor}'],
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = rclpy.create_node('bench_drivetrain')
    qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
    pubs = [node.create_publisher(Float64MultiArray, f'/{b}/accel', qos) for b in names]
    joints = [node.create_publisher(JointState, f'/{b}/joint_states', 10) for b in names]
    diag = {}

    def on_diag(msg):
        for st in msg.status:
            diag[st.name] = {kv.key: kv.value for kv in st.values}
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
    end = time.monotonic() + 60.0
    while any(p.get_subscription_count() == 0 for p in pubs) and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    base_ns = time.time_ns()
    t_start = time.monotonic()
    cpu0 = me0 = None
    measured = None
    for k in range(n_frames):
        due = t_start + k * FRAME / FS
        while True:
            left = due - time.monotonic()
            if left <= 0:
                break
            rclpy.spin_once(node, timeout_sec=min(left, 0.01))
        stamp = base_ns + int(round(k * FRAME / FS * 1e9))
        sec, nsec = divmod(stamp, 1_000_000_000)
        for i, pub in enumerate(pubs):
            pub.publish(frame_message(data[i % len(data)][k], sec, nsec, FS, k))
            if k % 3 == 0:  # about 17 Hz
                js = JointState()
                js.header.stamp.sec, js.header.stamp.nanosec = sec, nsec
                js.name, js.velocity = ['shaft'], [2 * math.pi * 20.0]
                joints[i].publish(js)
        elapsed = time.monotonic() - t_start
        if cpu0 is None and elapsed >= warm_up:
            cpu0, me0, t0 = cpu_seconds(est.pid), time.process_time(), time.monotonic()
        if cpu0 is not None and elapsed >= warm_up + seconds:
            dt = time.monotonic() - t0
            measured = {'cpu': (cpu_seconds(est.pid) - cpu0) / dt, 'rss': rss_mb(est.pid),
                        'publisher_cpu': (time.process_time() - me0) / dt,
                        'lag_s': time.monotonic() - due}
            break
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.1)
    est.send_signal(signal.SIGINT)
    t_stop = time.monotonic()
    code = est.wait(timeout=30)
    measured['stop_s'] = time.monotonic() - t_stop
    measured['exit'] = code
    node.destroy_node()
    rclpy.try_shutdown()
    measured['noise_std'] = std
    measured['bearings'] = []
    for k, b in enumerate(names):
        stream = diag.get(f'{b}/spall_estimator: Input stream', {})
        estimate = diag.get(f'{b}/spall_estimator: Spall estimate', {})
        measured['bearings'].append((b, widths[k % len(widths)], stream.get('Frames received'),
                                     stream.get('Dropped frames (seq gaps)'),
                                     estimate.get('Spall width (mm)'),
                                     estimate.get('Estimate basis')))
    return measured


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--bearings', default='1,4,8', help='comma-separated process sizes')
    parser.add_argument('--seconds', type=float, default=60.0, help='measured stream [s]')
    parser.add_argument('--warm-up', type=float, default=10.0, help='stream before [s]')
    parser.add_argument('--executor', choices=('events', 'single_threaded'), default='events')
    parser.add_argument('--noise-ratio', type=float, default=0.0, metavar='R',
                        help='white noise of std the impact peak over R (default none)')
    parser.add_argument('--widths', default='0,1,2,3', metavar='MM',
                        help='comma-separated spall widths of the bearings in turn [mm]')
    args = parser.parse_args()
    widths = tuple(float(v) * 1e-3 for v in args.widths.split(','))
    print(f'estimator process, 51.2 kHz, 1024-sample frames, {args.seconds:g} s measured '
          f'after {args.warm_up:g} s, executor {args.executor}')
    for n in (int(v) for v in args.bearings.split(',')):
        m = run(n, args.seconds, args.warm_up, args.executor, args.noise_ratio, widths)
        if m['noise_std']:
            print(f'noise std {m["noise_std"]:.2f} m/s^2 (ratio {args.noise_ratio:g})')
        print(f'{n} bearing{"s" if n > 1 else ""}: CPU {100 * m["cpu"]:.1f}% of a core '
              f'({100 * m["cpu"] / n:.1f}% per bearing), RSS {m["rss"]:.0f} MB; publisher '
              f'{100 * m["publisher_cpu"]:.1f}%, behind by {1e3 * m["lag_s"]:.0f} ms; '
              f'SIGINT to exit {m["stop_s"]:.2f} s (code {m["exit"]})')
        for name, width, frames, dropped, got, basis in m['bearings']:
            print(f'    {name}: simulated {width * 1e3:g} mm, frames {frames}, dropped '
                  f'{dropped}, width {got or "none"} mm ({basis or "no basis"})')


if __name__ == '__main__':
    main()
