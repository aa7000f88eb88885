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
Convert a recording (WAV, CSV, NPY, MAT) into a bag of the project's frames.

Reads one channel of --input (see --format, --channel, --sample-rate, --units,
--scale), writes it to /accel in the frame format, and the shaft speed (--shaft-hz,
or a MAT file's *RPM variable) to /joint_states ten times a second. The source file,
channel, scale and units go into the bag's metadata (custom_data
"spall_estimator.source"). The bag replays through the estimator node
(ros2 bag play, or the replay node) and reads with `estimate --bag`.
"""

from __future__ import annotations

import argparse
import math

from spall_estimator.cli.common import add_recording_arguments, positive_float, positive_int
from spall_estimator.cli.common import read_input

#: /joint_states samples per second of signal
SPEED_RATE = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    parser.add_argument('--input', required=True, metavar='FILE',
                        help='the recording: WAV, CSV/TXT, NPY/NPZ or MAT')
    parser.add_argument('--out', required=True, metavar='BAG',
                        help='bag directory to create (must not exist)')
    add_recording_arguments(parser)
    parser.add_argument('--shaft-hz', type=positive_float, metavar='HZ',
                        help="shaft speed [Hz] for /joint_states (default: a MAT file's "
                        '*RPM variable; without either no /joint_states is written)')
    parser.add_argument('--frame-size', type=positive_int, default=1024, metavar='N',
                        help='samples per /accel frame (default 1024)')
    parser.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                        help='bag storage (default mcap, as Jazzy records)')


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    from spall_estimator.transport import bags
    from spall_estimator.transport.recordings import frames_of

    rec = read_input(args)
    shaft_hz = args.shaft_hz if args.shaft_hz is not None else rec.shaft_hz
    source = rec.metadata()
    if args.shaft_hz is not None:
        source['shaft_hz'], source['shaft_source'] = shaft_hz, 'argument'
    start_ns = int(round(args.start_stamp * 1e9))
    every = 1.0 / SPEED_RATE
    next_speed = 0.0
    with bags.BagWriter(args.out, storage=args.storage, source=source) as writer:
        for frame in frames_of(rec, args.frame_size, start_ns):
            t = (frame.stamp_ns - start_ns) * 1e-9
            if shaft_hz is not None and t >= next_speed - 1e-12:
                writer.write_speed(frame.stamp_ns, shaft_hz,
                                   math.fmod(2.0 * math.pi * shaft_hz * t, 2.0 * math.pi))
                next_speed += every * max(1, math.ceil((t - next_speed) / every + 1e-9))
            writer.write_frame(frame)
    speed = (f'{writer.speeds_written} on {bags.SPEED_TOPIC} (shaft {shaft_hz:g} Hz, '
             f'{source["shaft_source"]})' if shaft_hz is not None else
             f'no {bags.SPEED_TOPIC} (no shaft speed: pass --shaft-hz; estimate will use '
             'its --shaft-hz or the config)')
    print(f'wrote {args.out}: {writer.frames_written} frames on {bags.ACCEL_TOPIC} '
          f'({rec.samples.size} samples at {rec.sample_rate:g} Hz, {rec.duration:.3f} s), '
          f'{speed}')
    print(f'  from {rec.source} ({rec.format}), channel {rec.channel} of '
          f'{len(rec.channels)}, scale {rec.scale:g} to {rec.units}, rate from the '
          f'{rec.rate_source}')
    return 0
