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
Faults and scale (issue 8): restarts mid-stream, and several bearings on one machine.

``restart``: the estimator is killed (SIGKILL) mid-stream and started again; prints how
long after its first new frame it publishes a valid estimate again (goal: within 1 s of
new data). Then the simulator is killed and restarted; prints whether the estimator saw
it as a source restart (seq reset) and kept running.

``scale``: N namespaced simulator and estimator pairs at real time; prints, per pair, the
frame rate and the dropped frames the estimator saw, and how many kept real time with no
gaps.

Run: .venv/bin/python benchmarks/bench_faults.py restart
     .venv/bin/python benchmarks/bench_faults.py scale [--pairs 8] [--seconds 30]
"""

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))

REPO = Path(__file__).resolve().parent.parent
LIB = Path(sys.prefix) / 'lib' / 'spall_estimator'
PARAMS = ['--ros-args', '--params-file', str(REPO / 'config' / 'table1.yaml')]


def start(name, ns=None):
    extra = ['-r', f'__ns:=/{ns}', '-p', f'hardware_id:={ns}'] if ns else []
    return subprocess.Popen([str(LIB / name), *PARAMS, *extra], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    return proc.wait(timeout=30)


def listener(ns_list):
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64
    rclpy.init()
    node = rclpy.create_node('bench_faults')
    state = {'widths': [], 'diag': {}}
    for ns in ns_list:
        topic = f'/{ns}/spall/width' if ns else 'spall/width'
        node.create_subscription(Float64, topic,
                                 lambda m, ns=ns: state['widths'].append((time.monotonic(),
                                                                          ns, m.data)), 10)

    def on_diag(msg):
        # every estimator reports on /diagnostics; its hardware_id names the bearing
        for st in msg.status:
            ns = st.hardware_id if st.hardware_id in ns_list else None
            state['diag'][(ns, st.name)] = {kv.key: kv.value for kv in st.values}
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
    return rclpy, node, state


def spin(rclpy, node, seconds, until=None):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
        if until is not None and until():
            return True
    return False


def restart() -> None:
    rclpy, node, state = listener([None])
    sim = start('simulator')
    est = start('estimator')
    spin(rclpy, node, 60, until=lambda: len(state['widths']) > 3)
    est.send_signal(signal.SIGKILL)
    est.wait()
    spin(rclpy, node, 1.0)
    n = len(state['widths'])
    t_start = time.monotonic()
    est = start('estimator')
    # its first new frame: the first diagnostics that count frames
    spin(rclpy, node, 60, until=lambda: state['diag'].get(
        (None, 'spall_estimator: Input stream'), {}).get('Frames received', '0') != '0')
    ok = spin(rclpy, node, 60, until=lambda: len(state['widths']) > n)
    t_valid = state['widths'][-1][0] if ok else float('nan')
    frames = state['diag'].get((None, 'spall_estimator: Input stream'), {})
    rate = 51200 / 1024
    first_frame = t_valid - int(frames.get('Frames received', '0')) / rate
    print(f'estimator restart: a valid estimate {t_valid - t_start:.2f} s after the restart '
          f'command (process start, imports and discovery included); about '
          f'{t_valid - first_frame:.2f} s of new data (frames received / 50 Hz) before it; '
          f'width {state["widths"][-1][2] * 1e3:.4f} mm')
    sim.send_signal(signal.SIGKILL)
    sim.wait()
    spin(rclpy, node, 1.0)
    sim = start('simulator')
    spin(rclpy, node, 60, until=lambda: state['diag'].get(
        (None, 'spall_estimator: Input stream'), {}).get('Source restarts', '0') != '0')
    s = state['diag'].get((None, 'spall_estimator: Input stream'), {})
    alive = est.poll() is None
    n = len(state['widths'])
    spin(rclpy, node, 10, until=lambda: len(state['widths']) > n)
    restarts, dropped = s.get('Source restarts'), s.get('Dropped frames (seq gaps)')
    print(f'simulator restart: estimator alive {alive}, source restarts seen '
          f'{restarts}, dropped {dropped}, '
          f'estimates again: {len(state["widths"]) > n}; exit codes {stop(sim)}, {stop(est)}')
    node.destroy_node()
    rclpy.try_shutdown()


def scale(pairs: int, seconds: float) -> None:
    names = [f'bearing_{k}' for k in range(pairs)]
    rclpy, node, state = listener(names)
    procs = [start('estimator', ns) for ns in names] + [start('simulator', ns) for ns in names]
    # wait until every pair streams, then measure

    def streaming(ns):
        st = state['diag'].get((ns, 'spall_estimator: Input stream'), {})
        return st.get('Frames received', '0') != '0'

    spin(rclpy, node, 180, until=lambda: all(streaming(ns) for ns in names))
    before = {ns: dict(state['diag'].get((ns, 'spall_estimator: Input stream'), {}))
              for ns in names}
    t0 = time.monotonic()
    spin(rclpy, node, seconds)
    elapsed = time.monotonic() - t0
    good = 0
    for ns in names:
        a, b = before[ns], state['diag'].get((ns, 'spall_estimator: Input stream'), {})
        frames = int(b.get('Frames received', 0)) - int(a.get('Frames received', 0))
        key = 'Dropped frames (seq gaps)'
        gaps = int(b.get(key, 0)) - int(a.get(key, 0))
        rate = frames / elapsed
        ok = gaps == 0 and rate > 0.97 * 50.0
        good += ok
        print(f'{ns}: {rate:.1f} frames/s, {gaps} dropped{"" if ok else "  (not real time)"}')
    codes = [stop(p) for p in procs]
    print(f'{good} of {pairs} pairs kept real time with no gaps over {elapsed:.0f} s '
          f'(nominal 50 frames/s); exit codes {sorted(set(codes))}')
    node.destroy_node()
    rclpy.try_shutdown()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('what', choices=('restart', 'scale'))
    parser.add_argument('--pairs', type=int, default=8)
    parser.add_argument('--seconds', type=float, default=30.0)
    args = parser.parse_args()
    if args.what == 'restart':
        restart()
    else:
        scale(args.pairs, args.seconds)


if __name__ == '__main__':
    main()
