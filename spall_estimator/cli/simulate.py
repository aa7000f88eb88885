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
Simulate the bearing and write a rosbag2 bag.

Writes ``/accel`` frames (the frame format) and ``/joint_states`` (joint
``shaft``, rad/s, 20 Hz) from the general or reduced model, each message
stamped with its frame's time; the simulated truth goes into the bag's metadata.
"""

from __future__ import annotations

import argparse
import math
import time

from spall_estimator import __version__
from spall_estimator.cli.common import add_config_argument, non_negative_float
from spall_estimator.cli.common import operating_point, positive_float, positive_int
from spall_estimator.cli.progress import Progress
from spall_estimator.errors import ConfigError
from spall_estimator.simulation.sensor import sensor_options
from spall_estimator.simulation.shaft import ShaftSchedule
from spall_estimator.simulation.simulator import BearingSimulator, MODELS
from spall_estimator.transport import bags
from spall_estimator.transport import frames as ff

SPEED_RATE_HZ = 20.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    parser.add_argument('--width', type=non_negative_float, required=True, metavar='M',
                        help='spall width [m] (0 for a healthy bearing)')
    parser.add_argument('--growth-rate', type=non_negative_float, default=0.0, metavar='M/S',
                        help='the spall grows at this rate from --width on [m/s] (default 0)')
    parser.add_argument('--duration', type=positive_float, required=True, metavar='S',
                        help='simulated time [s]')
    parser.add_argument('--out', required=True, metavar='BAG',
                        help='bag directory to create (must not exist)')
    add_config_argument(parser)
    parser.add_argument('--model', choices=MODELS, default='general',
                        help='general (multi-body, Sect. 3) or reduced (Sect. 2.3)')
    parser.add_argument('--noise-std', type=non_negative_float, default=0.0, metavar='A',
                        help='white noise std [m/s^2] (default 0)')
    parser.add_argument('--mode', action='append', default=[], type=_mode, metavar='HZ[:Z[:G]]',
                        help='a structural mode between ring and sensor (housing, mount): '
                        'natural frequency [Hz], damping ratio (default 0.05) and '
                        'participation (default 1); repeat for modes in cascade')
    parser.add_argument('--warm-shift', type=float, default=0.0, metavar='F',
                        help="relative change of the modes' frequencies as the machine warms "
                        '(-0.1: a mount 10%% softer once warm; default 0)')
    parser.add_argument('--warm-seconds', type=positive_float, default=60.0, metavar='S',
                        help='thermal time constant of that change [s] (default 60)')
    parser.add_argument('--shaft-harmonics', type=_amplitudes, default=(), metavar='A1,A2,..',
                        help="amplitudes of the shaft speed's harmonics [m/s^2]")
    parser.add_argument('--gear-teeth', type=int, default=0, metavar='N',
                        help='teeth of a gear on the shaft (mesh = N x shaft speed)')
    parser.add_argument('--gear-harmonics', type=_amplitudes, default=(), metavar='A1,A2,..',
                        help="amplitudes of the gear mesh's harmonics [m/s^2]")
    parser.add_argument('--pwm-carrier', type=non_negative_float, default=0.0, metavar='HZ',
                        help="a motor drive's PWM carrier frequency [Hz] (default none)")
    parser.add_argument('--pwm-amplitudes', type=_amplitudes, default=(), metavar='A0,A1,..',
                        help='amplitudes of the carrier, then of its sidebands at +-2, +-4, '
                        '... times the electrical frequency [m/s^2]')
    parser.add_argument('--pole-pairs', type=positive_int, default=2, metavar='N',
                        help="the motor's pole pairs (electrical frequency = N x shaft speed; "
                        'default 2)')
    parser.add_argument('--slip', type=non_negative_float, default=0.0, metavar='F',
                        help="std of the cage's random speed factor per ball-pass period "
                        '(0.01 for 1%%)')
    parser.add_argument('--speed-drift', type=non_negative_float, default=0.0, metavar='F',
                        help='relative std of a slow random drift of the shaft speed')
    parser.add_argument('--drift-seconds', type=positive_float, default=2.0, metavar='S',
                        help='correlation time of the drift [s] (default 2)')
    parser.add_argument('--seed', type=int, default=0, metavar='N', help='noise seed')
    parser.add_argument('--storage', choices=bags.STORAGES, default='mcap',
                        help='rosbag2 storage (default mcap, as Jazzy)')
    parser.add_argument('--sample-rate', type=positive_float, default=51200.0, metavar='HZ',
                        help='output sample rate [Hz] (default 51200)')
    parser.add_argument('--frame-size', type=positive_int, default=1024, metavar='N',
                        help='samples per frame (default 1024)')
    parser.add_argument('--start-stamp', type=non_negative_float, default=None, metavar='S',
                        help='stamp of the first sample [s since the epoch] (default: now)')
    parser.add_argument('--quiet', action='store_true', help='no progress output')


def _mode(text: str) -> tuple[float, float, float]:
    parts = [positive_float(v) for v in text.split(':')]
    if not 1 <= len(parts) <= 3:
        raise argparse.ArgumentTypeError(f'a mode is HZ[:DAMPING[:GAIN]], got {text!r}')
    return tuple(parts + [0.05, 1.0][len(parts) - 1:])


def _amplitudes(text: str) -> tuple[float, ...]:
    return tuple(non_negative_float(v) for v in text.split(',') if v.strip())


def chain_parameters(args: argparse.Namespace) -> dict:
    """
    Give the ``sensor.*`` parameters the command line's chain options stand for.

    :param args: parsed arguments.
    :returns: ``{parameter name: value}``, as in a parameter file.
    """
    return {'noise.std': args.noise_std,
            'sensor.modes.frequencies': [m[0] for m in args.mode],
            'sensor.modes.dampings': [m[1] for m in args.mode] or [0.05],
            'sensor.modes.gains': [m[2] for m in args.mode] or [1.0],
            'sensor.modes.warm_shift': args.warm_shift,
            'sensor.modes.warm_seconds': args.warm_seconds,
            'sensor.shaft_harmonics': list(args.shaft_harmonics),
            'sensor.gear.teeth': args.gear_teeth,
            'sensor.gear.harmonics': list(args.gear_harmonics),
            'sensor.pwm.carrier': args.pwm_carrier,
            'sensor.pwm.amplitudes': list(args.pwm_amplitudes),
            'sensor.pwm.pole_pairs': args.pole_pairs,
            'sensor.slip': args.slip, 'sensor.speed_drift': args.speed_drift,
            'sensor.drift_seconds': args.drift_seconds}


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    config, shaft_hz, load = operating_point(args)
    try:
        sim = BearingSimulator(config.bearing, args.width, shaft_hz, load, model=args.model,
                               sample_rate=args.sample_rate,
                               sensor=sensor_options(chain_parameters(args)), seed=args.seed)
    except ValueError as err:
        raise ConfigError(str(err)) from err
    sim.set_growth(args.growth_rate)
    start = args.start_stamp if args.start_stamp is not None else math.floor(time.time())
    start_ns = int(round(start * 1e9))
    n_frames = max(1, int(math.ceil(args.duration * args.sample_rate / args.frame_size)))
    truth = {'width_m': args.width, 'growth_rate_m_s': args.growth_rate,
             'shaft_hz': shaft_hz, 'load_n': load, 'model': args.model,
             'seed': args.seed, 'noise_std_m_s2': args.noise_std,
             'sensor': chain_parameters(args),
             'sample_rate_hz': args.sample_rate, 'frame_size': args.frame_size,
             'duration_s': n_frames * args.frame_size / args.sample_rate,
             'start_stamp_ns': start_ns, 'config': str(config.source),
             'spall_estimator_version': __version__}
    progress = Progress(truth['duration_s'], f'simulating {args.out}',
                        enabled=not args.quiet and truth['duration_s'] >= 2.0)
    with bags.BagWriter(args.out, storage=args.storage, truth=truth) as writer:
        shaft = ShaftSchedule(SPEED_RATE_HZ)
        for frame in sim.frames(args.frame_size, n_frames):
            t_ns = start_ns + int(round(frame.t0 * 1e9))
            sec, nsec = ff.split_stamp(t_ns)
            writer.write_frame(ff.AccelFrame(sec, nsec, frame.sample_rate, frame.seq,
                                             frame.samples))
            for t, angle in shaft.due(frame.t0 + frame.samples.size / frame.sample_rate,
                                      frame.shaft_hz):
                writer.write_speed(start_ns + int(round(t * 1e9)), frame.shaft_hz, angle)
            progress.update(sim.time)
    if not args.quiet:
        print(f'wrote {args.out}: {writer.frames_written} frames on {bags.ACCEL_TOPIC}, '
              f'{writer.speeds_written} on {bags.SPEED_TOPIC} ({truth["duration_s"]:.3f} s, '
              f'{args.model} model, width {args.width * 1e3:g} mm)')
    return 0
