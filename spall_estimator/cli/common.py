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

"""Arguments and helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math

from spall_estimator.config import Config, load_config


def _finite(text: str, allow_zero: bool) -> float:
    try:
        value = float(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from err
    if not math.isfinite(value) or value < 0.0 or (value == 0.0 and not allow_zero):
        kind = 'non-negative' if allow_zero else 'positive'
        raise argparse.ArgumentTypeError(f'{text!r} must be a {kind} finite number')
    return value


def positive_float(text: str) -> float:
    """
    Parse a positive finite number for argparse.

    :param text: the argument.
    :returns: the number.
    :raises argparse.ArgumentTypeError: with a one-line reason.
    """
    return _finite(text, allow_zero=False)


def non_negative_float(text: str) -> float:
    """
    Parse a non-negative finite number for argparse.

    :param text: the argument.
    :returns: the number.
    :raises argparse.ArgumentTypeError: with a one-line reason.
    """
    return _finite(text, allow_zero=True)


def positive_int(text: str) -> int:
    """
    Parse a positive whole number for argparse.

    :param text: the argument.
    :returns: the number.
    :raises argparse.ArgumentTypeError: with a one-line reason.
    """
    try:
        value = int(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'{text!r} is not a whole number') from err
    if value < 1:
        raise argparse.ArgumentTypeError(f'{text!r} must be at least 1')
    return value


def add_config_argument(parser: argparse.ArgumentParser) -> None:
    """
    Add ``--config``, ``--shaft-hz`` and ``--load``.

    :param parser: a subcommand's parser.
    """
    parser.add_argument('--config', metavar='YAML',
                        help='ROS 2 parameter file with the bearing (default: '
                             'config/table1.yaml, the Table 1 bearing)')
    parser.add_argument('--shaft-hz', type=positive_float, metavar='HZ',
                        help='shaft speed [Hz] (default: shaft_speed of the config)')
    parser.add_argument('--load', type=positive_float, metavar='N',
                        help='radial load [N] (default: radial_load of the config)')


def operating_point(args: argparse.Namespace) -> tuple[Config, float, float]:
    """
    Resolve the configuration, shaft speed and load of a command.

    :param args: parsed arguments with ``config``, ``shaft_hz`` and ``load``.
    :returns: ``(config, shaft_hz, load_n)``.
    """
    config = load_config(args.config)
    shaft_hz = args.shaft_hz if args.shaft_hz is not None else config.shaft_speed
    load = args.load if args.load is not None else config.radial_load
    return config, shaft_hz, load


def add_recording_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the options that read a recording: format, channel, rate, units, scale, stamp.

    :param parser: a subcommand's parser (which has ``--input``).
    """
    from spall_estimator.transport.recordings import FORMATS, UNITS
    parser.add_argument('--format', choices=FORMATS,
                        help='format of --input (default: from its extension: .wav, '
                        '.csv/.txt/.tsv/.dat, .npy/.npz, .mat)')
    parser.add_argument('--channel', metavar='N|NAME',
                        help='channel of --input: an index from 0 (WAV, NPY, a CSV column) '
                        'or a name (a CSV header, an NPZ array, a MAT variable such as '
                        'X100_DE_time); default the first acceleration channel')
    parser.add_argument('--sample-rate', type=positive_float, metavar='HZ',
                        help='sample rate [Hz] (default: from the file: the WAV header, a '
                        "CSV 'time' column, a MAT 'fs' variable)")
    parser.add_argument('--units', choices=UNITS, default='m/s2',
                        help='units of the raw values times --scale (default m/s2; g is '
                        '9.80665 m/s^2)')
    parser.add_argument('--scale', type=float, default=1.0, metavar='S',
                        help='factor from the raw values (counts, volts) into --units '
                        '(default 1)')
    parser.add_argument('--start-stamp', type=non_negative_float, default=0.0, metavar='S',
                        help='stream time of the first sample [s] (default 0)')


def read_input(args: argparse.Namespace):
    """
    Read the recording named by ``--input`` with the recording options.

    :param args: parsed arguments of :func:`add_recording_arguments` and ``--input``.
    :returns: the :class:`~spall_estimator.transport.recordings.Recording`.
    :raises RecordingError: with a one-line reason.
    """
    from spall_estimator.transport.recordings import read_recording
    return read_recording(args.input, fmt=args.format, channel=args.channel,
                          sample_rate=args.sample_rate, units=args.units, scale=args.scale)


def open_stream(args: argparse.Namespace, topic: str):
    """
    Open ``--bag`` or ``--input`` as a stream of frames and speed samples.

    :param args: parsed arguments with ``bag`` and ``input``.
    :param topic: the acceleration topic of a bag.
    :returns: ``(reader, label)``: an object with ``items()``, ``truth``, ``damage`` and
        ``source``, and how to name it in messages.
    """
    if getattr(args, 'input', None):
        from spall_estimator.transport.recordings import RecordingStream
        rec = read_input(args)
        start_ns = int(round(args.start_stamp * 1e9))
        return RecordingStream(rec, shaft_hz=args.shaft_hz, start_ns=start_ns), \
            f'recording {args.input}'
    from spall_estimator.transport import bags
    return bags.BagReader(args.bag, topic=topic), f'bag {args.bag}'


def add_input_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add ``--bag`` or ``--input`` (one of them) and the recording options.

    :param parser: a subcommand's parser.
    """
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument('--bag', help='rosbag2 bag to read')
    source.add_argument('--input', metavar='FILE',
                        help='a recording to read instead: WAV, CSV/TXT, NPY/NPZ or MAT '
                        '(see --format, --channel, --sample-rate, --units, --scale)')
    add_recording_arguments(parser)


def save_figure(fig, path: str, dpi: int = 100) -> None:
    """
    Write a matplotlib figure and close it; an unwritable path is one clear error.

    :param fig: the figure.
    :param path: the PNG to write.
    :param dpi: its resolution [dots per inch].
    :raises SpallEstimatorError: if the file cannot be written.
    """
    import matplotlib.pyplot as plt
    from spall_estimator.errors import SpallEstimatorError
    try:
        fig.savefig(path, dpi=dpi)
    except OSError as err:
        raise SpallEstimatorError(f'cannot write {path}: {err.strerror}') from err
    finally:
        plt.close(fig)
