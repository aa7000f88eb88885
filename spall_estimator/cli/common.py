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
