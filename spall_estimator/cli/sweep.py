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
Sweep the general model over widths, loads and speeds into one CSV.

Each grid point is one ball passage of the general model (its A, B, C, D times and
peaks) with every closed form's time-to-impact beside it. Runs over the local cores
(--workers) or on a Dask cluster (--scheduler); the results are the same either way.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from spall_estimator.cli.common import positive_int


def _floats(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(',') if v.strip()]
    except ValueError as err:
        raise argparse.ArgumentTypeError(f'{text!r} is not a comma-separated list of '
                                         'numbers') from err
    if not values or any(not v > 0 for v in values):
        raise argparse.ArgumentTypeError(f'{text!r}: give positive numbers')
    return values


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    parser.add_argument('--widths', type=_floats, required=True, metavar='M,M,...',
                        help='spall widths [m]')
    parser.add_argument('--masses', type=_floats, default=[14.37], metavar='KG,...',
                        help='inner ring masses [kg], radial load m g (default 14.37)')
    parser.add_argument('--speeds', type=_floats, default=[20.0], metavar='HZ,...',
                        help='shaft speeds [Hz] (default 20)')
    parser.add_argument('--out', required=True, metavar='FILE.csv')
    parser.add_argument('--workers', type=positive_int, default=1, metavar='N')
    parser.add_argument('--scheduler', metavar='ADDRESS', help='Dask distributed scheduler')
    parser.add_argument('--quiet', action='store_true', help='no progress bar')


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    from spall_estimator.reproduction import figures
    rows = figures.sweep(args.widths, args.masses, args.speeds, args.workers, args.scheduler,
                         progress=not args.quiet)
    figures.write_csv(Path(args.out), rows)
    print(f'wrote {args.out}: {len(rows)} passages')
    return 0
