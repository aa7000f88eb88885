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
Run both nodes on the embedded default (Table 1) and report what the estimator finds.

Starts the installed ``simulator`` and ``estimator`` executables with
``config/table1.yaml``, listens to ``spall/width`` and ``/diagnostics`` for a few
seconds of stream, and prints the estimated width and its interval beside the
simulated one. The README's main command runs it. With ``--bearings N`` it runs a
drivetrain of N bearings (the first healthy, the others with spalls of 1, 2, 3, 1.5,
2.5 ... mm) in two processes and prints a line per bearing.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from spall_estimator.cli.common import non_negative_float, positive_float
from spall_estimator.config import default_config_path
from spall_estimator.errors import SpallEstimatorError

STARTUP_TIMEOUT_S = 120.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    parser.add_argument('--seconds', type=positive_float, default=8.0, metavar='S',
                        help='how long to listen [s] (default 8)')
    parser.add_argument('--width', type=non_negative_float, default=0.002, metavar='M',
                        help='simulated spall width [m] (default 0.002)')
    parser.add_argument('--config', metavar='YAML', help='parameter file (default Table 1)')
    parser.add_argument('--fast', action='store_true',
                        help='let the simulator run as fast as it can (default: real time)')
    parser.add_argument('--bearings', type=int, default=0, metavar='N',
                        help='simulate a drivetrain of N bearings in one simulator and one '
                        'estimator process (default 0: one bearing, as the README runs it)')


def executable(name: str) -> Path:
    """
    Find an installed executable of the package (``lib/spall_estimator`` as ROS puts it).

    :param name: executable name.
    :returns: its path.
    :raises SpallEstimatorError: if it is not installed.
    """
    for prefix in [Path(sys.prefix)] + [Path(p) for p in
                                        os.environ.get('AMENT_PREFIX_PATH', '').split(':') if p]:
        path = prefix / 'lib' / 'spall_estimator' / name
        if path.is_file():
            return path
    raise SpallEstimatorError(f'the {name} executable is not installed (run scripts/setup.sh)')


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    if args.bearings:
        return _drivetrain(args)
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64

    params = args.config or str(default_config_path())
    with tempfile.TemporaryDirectory() as tmp:
        demo = Path(tmp) / 'demo.yaml'
        demo.write_text('/**:\n  ros__parameters:\n'
                        f'    spall:\n      width: {float(args.width)!r}\n'
                        f"    realtime: {'false' if args.fast else 'true'}\n"
                        '    speed:\n      source: joint_states\n')
        procs = [subprocess.Popen([str(executable(name)), '--ros-args', '--params-file', params,
                                   '--params-file', str(demo)], stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True)
                 for name in ('estimator', 'simulator')]
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node('spall_demo', context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        widths: list[float] = []
        diag: dict[str, object] = {}
        node.create_subscription(Float64, 'spall/width', lambda m: widths.append(m.data), 10)

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                diag[st.name] = st

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
        print(f'demo: Table 1 bearing ({params}), simulated spall {args.width * 1e3:g} mm; '
              f'listening {args.seconds:g} s of stream ...', flush=True)

        def streaming() -> bool:
            st = diag.get('spall_estimator: Input stream')
            return st is not None and any(kv.key == 'Frames received' and kv.value != '0'
                                          for kv in st.values)

        # the first start on a machine compiles the model (numba caches it): wait for frames
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        end = None
        try:
            while time.monotonic() < (end if end is not None else deadline):
                executor.spin_once(timeout_sec=0.1)
                if end is None and streaming():
                    end = time.monotonic() + args.seconds
                if any(p.poll() is not None for p in procs):
                    break
        finally:
            for p in procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            codes = [p.wait(timeout=20) for p in procs]
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        logs = [p.stdout.read() for p in procs]
    est = diag.get('spall_estimator: Spall estimate')
    stream = diag.get('spall_estimator: Input stream')
    if est is None or not widths:
        print('demo: no estimate arrived; node output follows', file=sys.stderr)
        for log in logs:
            print(log, file=sys.stderr)
        return 1
    values = {kv.key: kv.value for kv in est.values}
    sv = {kv.key: kv.value for kv in stream.values} if stream is not None else {}
    raw = est.level
    code = int.from_bytes(raw, 'little') if isinstance(raw, bytes) else int(raw)
    level = {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}[code]
    width, low, high = (values['Spall width (mm)'], values['Interval low (mm)'],
                        values['Interval high (mm)'])
    print(f'estimated spall width {width} mm (95% interval {low}-{high} mm) '
          f"from {values['Passages']} passages, simulated {args.width * 1e3:g} mm")
    print(f"time to impact {values['Time to impact (ms)']} ms, method {values['Method']}, "
          f'health {level}: {est.message}')
    print(f"stream: {sv.get('Frames received', '?')} frames, "
          f"{sv.get('Dropped frames (seq gaps)', '?')} dropped; exit codes {codes}")
    return 0 if all(c == 0 for c in codes) else 1


#: spalls of a drivetrain demo's bearings after the first, healthy one [m]
DRIVETRAIN_WIDTHS = (1e-3, 2e-3, 3e-3, 1.5e-3, 2.5e-3, 3.5e-3, 0.75e-3)


def _level(raw: object) -> str:
    code = int.from_bytes(raw, 'little') if isinstance(raw, bytes) else int(raw)
    return {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}[code]


def _drivetrain(args: argparse.Namespace) -> int:
    """Run N simulated bearings through one estimator process; a line per bearing."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray

    n = args.bearings
    if not 1 <= n <= 16:
        raise SpallEstimatorError(f'--bearings must lie in [1, 16], got {n}')
    names = [f'bearing_{k + 1}' for k in range(n)]
    widths = [0.0] + [DRIVETRAIN_WIDTHS[k % len(DRIVETRAIN_WIDTHS)] for k in range(n - 1)]
    params = args.config or str(default_config_path())
    with tempfile.TemporaryDirectory() as tmp:
        demo = Path(tmp) / 'drivetrain.yaml'
        text = ('/**:\n  ros__parameters:\n'
                f"    realtime: {'false' if args.fast else 'true'}\n")
        for k, (name, width) in enumerate(zip(names, widths)):
            text += (f'/{name}/bearing_simulator:\n  ros__parameters:\n'
                     f'    spall:\n      width: {float(width)!r}\n    seed: {k}\n')
        demo.write_text(text)
        bearings = f"bearings:=[{', '.join(names)}]"
        procs = [subprocess.Popen([str(executable(exe)), '--ros-args', '--params-file', params,
                                   '--params-file', str(demo), '-p', bearings],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                 for exe in ('estimator', 'simulator')]
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node('spall_demo', context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        diag: dict[str, object] = {}

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                diag[st.name] = st

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)
        print(f'demo: a drivetrain of {n} Table 1 bearings ({params}), spalls '
              + ', '.join(f'{w * 1e3:g}' for w in widths)
              + f' mm; listening {args.seconds:g} s of stream ...', flush=True)

        def frames(name: str) -> int:
            st = diag.get(f'{name}/spall_estimator: Input stream')
            values = {kv.key: kv.value for kv in st.values} if st is not None else {}
            return int(values.get('Frames received', '0') or 0)

        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        end = None
        t_cpu = None
        try:
            while time.monotonic() < (end if end is not None else deadline):
                executor.spin_once(timeout_sec=0.1)
                if end is None and all(frames(b) > 0 for b in names):
                    end = time.monotonic() + args.seconds
                    t_cpu = ([_cpu(p.pid) for p in procs], time.monotonic())
                if any(p.poll() is not None for p in procs):
                    break
            cpu = ([(_cpu(p.pid) - c0) / (time.monotonic() - t_cpu[1])
                    for p, c0 in zip(procs, t_cpu[0])] if t_cpu else [math.nan, math.nan])
        finally:
            for p in procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            codes = [p.wait(timeout=20) for p in procs]
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        logs = [p.stdout.read() for p in procs]
    if end is None:
        print('demo: not every bearing streamed; node output follows', file=sys.stderr)
        for log in logs:
            print(log, file=sys.stderr)
        return 1
    ok = True
    for name, width in zip(names, widths):
        est = diag.get(f'{name}/spall_estimator: Spall estimate')
        stream = diag.get(f'{name}/spall_estimator: Input stream')
        v = {kv.key: kv.value for kv in est.values} if est is not None else {}
        sv = {kv.key: kv.value for kv in stream.values} if stream is not None else {}
        got = (f"{v['Spall width (mm)']} mm ({v['Interval low (mm)']}-"
               f"{v['Interval high (mm)']})" if v.get('Spall width (mm)') else 'no width')
        health = f'{_level(est.level)}: {est.message}' if est is not None else 'no status'
        dropped = sv.get('Dropped frames (seq gaps)', '?')
        ok = ok and dropped == '0'
        print(f'{name}: simulated {width * 1e3:g} mm -> {got}; {health}; '
              f"{sv.get('Frames received', '?')} frames, {dropped} dropped")
    print(f'CPU of one core: estimator process {100 * cpu[0]:.0f}%, simulator process '
          f'{100 * cpu[1]:.0f}%; exit codes {codes}')
    return 0 if ok and all(c == 0 for c in codes) else 1


def _cpu(pid: int) -> float:
    """CPU time of a process so far, from /proc [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
