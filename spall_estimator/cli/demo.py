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
2.5 ... mm): one estimator process for all, one simulator process per four bearings,
and prints a line per bearing.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from spall_estimator.cli.common import non_negative_float, positive_float
from spall_estimator.config import default_config_path, parameters_of_file
from spall_estimator.errors import SpallEstimatorError
from spall_estimator.parameters import SIMULATOR_DEFAULTS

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
                        help='simulate a drivetrain of N bearings: one estimator process, '
                        'a simulator process per four bearings (default 0: one bearing, as '
                        'the README runs it)')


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
    params = args.config or str(default_config_path())
    demo_text = ('/**:\n  ros__parameters:\n'
                 f'    spall:\n      width: {float(args.width)!r}\n'
                 f"    realtime: {'false' if args.fast else 'true'}\n"
                 '    speed:\n      source: joint_states\n')
    print(f'demo: Table 1 bearing ({params}), simulated spall {args.width * 1e3:g} mm; '
          f'listening {args.seconds:g} s of stream ...', flush=True)
    out = _run_nodes(params, demo_text, [('estimator', []), ('simulator', [])], [''],
                     args.seconds, widths_topic='spall/width')
    if out is None:
        return 1
    est = out.diag.get('spall_estimator: Spall estimate')
    stream = out.diag.get('spall_estimator: Input stream')
    if est is None or not out.widths:
        print('demo: no estimate arrived; node output follows', file=sys.stderr)
        for log in out.logs:
            print(log, file=sys.stderr)
        return 1
    values = _values(est)
    sv = _values(stream)
    width, low, high = (values['Spall width (mm)'], values['Interval low (mm)'],
                        values['Interval high (mm)'])
    print(f'estimated spall width {width} mm (95% interval {low}-{high} mm) '
          f"from {values['Passages']} passages, simulated {args.width * 1e3:g} mm")
    print(f"time to impact {values['Time to impact (ms)']} ms, method {values['Method']}, "
          f'health {_level(est.level)}: {est.message}')
    print(f"stream: {sv.get('Frames received', '?')} frames, "
          f"{sv.get('Dropped frames (seq gaps)', '?')} dropped; exit codes {out.codes}")
    return 0 if all(c == 0 for c in out.codes) else 1


#: bearings one simulator process of the drivetrain demo serves (about 80% of a core)
SIMULATED_PER_PROCESS = 4
#: spalls of a drivetrain demo's bearings after the first, healthy one [m]
DRIVETRAIN_WIDTHS = (1e-3, 2e-3, 3e-3, 1.5e-3, 2.5e-3, 3.5e-3, 0.75e-3)


def _level(raw: object) -> str:
    code = int.from_bytes(raw, 'little') if isinstance(raw, bytes) else int(raw)
    return {0: 'OK', 1: 'WARN', 2: 'ERROR', 3: 'STALE'}[code]


def _values(status: object) -> dict[str, str]:
    """Return the key-value pairs of a diagnostic status ({} for none)."""
    return {kv.key: kv.value for kv in status.values} if status is not None else {}


@dataclass
class _Outcome:
    """What a run of the two node processes left."""

    diag: dict[str, object]        # the last status of each name
    widths: list[float]            # spall/width as published (single bearing only) [m]
    codes: list[int]               # exit codes of the processes (estimator first)
    logs: list[str]                # their output
    cpu: list[float]               # their CPU over the listening window [share of a core]
    stream_rate: list[float]       # stream seconds received per second, per bearing [1]


def _run_nodes(params: str, demo_text: str, commands: list[tuple[str, list[str]]],
               prefixes: list[str], seconds: float,
               widths_topic: str | None = None) -> _Outcome | None:
    """
    Start the node processes, listen ``seconds`` once every bearing streams, stop them.

    :param params: the main parameter file.
    :param demo_text: a second parameter file's text (the demo's settings).
    :param commands: each process's executable and further ROS arguments (the
        estimator first).
    :param prefixes: status name prefix of each bearing ('' for a single node,
        ``'<name>/'`` in a drivetrain).
    :param seconds: listening time once every bearing streams [s].
    :param widths_topic: a width topic to collect, if any.
    :returns: the outcome, or None (after printing why) if a bearing never streamed.
    """
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float64

    sim = {**SIMULATOR_DEFAULTS, **parameters_of_file(params, 'bearing_simulator')}
    frame_seconds = sim['frame_size'] / sim['sample_rate']
    with tempfile.TemporaryDirectory() as tmp:
        demo = Path(tmp) / 'demo.yaml'
        demo.write_text(demo_text)
        procs = [subprocess.Popen([str(executable(exe)), '--ros-args', '--params-file', params,
                                   '--params-file', str(demo), *extra],
                                  stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
                 for exe, extra in commands]
        context = rclpy.Context()
        rclpy.init(context=context)
        node = rclpy.create_node('spall_demo', context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        diag: dict[str, object] = {}
        widths: list[float] = []
        if widths_topic:
            node.create_subscription(Float64, widths_topic, lambda m: widths.append(m.data), 10)

        def on_diag(msg: DiagnosticArray) -> None:
            for st in msg.status:
                diag[st.name] = st

        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 50)

        def frames(prefix: str) -> int:
            value = _values(diag.get(f'{prefix}spall_estimator: Input stream'))
            return int(value.get('Frames received', '0') or 0)

        # the first start on a machine compiles the model (numba caches it): wait for frames
        deadline = time.monotonic() + STARTUP_TIMEOUT_S
        end = start = None
        try:
            while time.monotonic() < (end if end is not None else deadline):
                executor.spin_once(timeout_sec=0.1)
                if end is None and all(frames(p) > 0 for p in prefixes):
                    end = time.monotonic() + seconds
                    start = ([_cpu(p.pid) for p in procs], [frames(p) for p in prefixes],
                             time.monotonic())
                if any(p.poll() is not None for p in procs):
                    break
            if start is not None:
                elapsed = time.monotonic() - start[2]
                cpu = [(_cpu(p.pid) - c0) / elapsed for p, c0 in zip(procs, start[0])]
                rate = [(frames(p) - f0) * frame_seconds / elapsed
                        for p, f0 in zip(prefixes, start[1])]
        finally:
            for p in procs:
                if p.poll() is None:
                    p.send_signal(signal.SIGINT)
            codes = [p.wait(timeout=20) for p in procs]
            node.destroy_node()
            rclpy.try_shutdown(context=context)
        logs = [p.stdout.read() for p in procs]
    if start is None:
        print('demo: not every bearing streamed; node output follows', file=sys.stderr)
        for log in logs:
            print(log, file=sys.stderr)
        return None
    return _Outcome(diag, widths, codes, logs, cpu, rate)


def _drivetrain(args: argparse.Namespace) -> int:
    """Run N simulated bearings through one estimator process; a line per bearing."""
    n = args.bearings
    if not 1 <= n <= 16:
        raise SpallEstimatorError(f'--bearings must lie in [1, 16], got {n}')
    names = [f'bearing_{k + 1}' for k in range(n)]
    widths = [0.0] + [DRIVETRAIN_WIDTHS[k % len(DRIVETRAIN_WIDTHS)] for k in range(n - 1)]
    params = args.config or str(default_config_path())
    text = ('/**:\n  ros__parameters:\n'
            f"    realtime: {'false' if args.fast else 'true'}\n")
    for k, (name, width) in enumerate(zip(names, widths)):
        text += (f'/{name}/bearing_simulator:\n  ros__parameters:\n'
                 f'    spall:\n      width: {float(width)!r}\n    seed: {k}\n')
    print(f'demo: a drivetrain of {n} Table 1 bearings ({params}), spalls '
          + ', '.join(f'{w * 1e3:g}' for w in widths)
          + f' mm; listening {args.seconds:g} s of stream ...', flush=True)
    # one simulator process per SIMULATED_PER_PROCESS bearings: a process is one core
    groups = [names[k:k + SIMULATED_PER_PROCESS]
              for k in range(0, n, SIMULATED_PER_PROCESS)]
    commands = [('estimator', ['-p', f"bearings:=[{', '.join(names)}]"])] + [
        ('simulator', ['-p', f"bearings:=[{', '.join(g)}]"]) for g in groups]
    out = _run_nodes(params, text, commands, [f'{name}/' for name in names], args.seconds)
    if out is None:
        return 1
    ok = True
    for name, width, rate in zip(names, widths, out.stream_rate):
        est = out.diag.get(f'{name}/spall_estimator: Spall estimate')
        v = _values(est)
        sv = _values(out.diag.get(f'{name}/spall_estimator: Input stream'))
        got = (f"{v['Spall width (mm)']} mm ({v['Interval low (mm)']}-"
               f"{v['Interval high (mm)']})" if v.get('Spall width (mm)') else 'no width')
        health = f'{_level(est.level)}: {est.message}' if est is not None else 'no status'
        dropped = sv.get('Dropped frames (seq gaps)', '?')
        ok = ok and dropped == '0'
        print(f'{name}: simulated {width * 1e3:g} mm -> {got}; {health}; '
              f"{sv.get('Frames received', '?')} frames, {dropped} dropped, "
              f'stream at {rate:.2f} x real time')
    sims = ', '.join(f'{100 * c:.0f}%' for c in out.cpu[1:])
    print(f'CPU of one core: estimator process {100 * out.cpu[0]:.0f}%, simulator '
          f"process{'es' if len(groups) > 1 else ''} {sims}; exit codes {out.codes}")
    return 0 if ok and all(c == 0 for c in out.codes) else 1


def _cpu(pid: int) -> float:
    """CPU time of a process so far, from /proc [s]."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')
