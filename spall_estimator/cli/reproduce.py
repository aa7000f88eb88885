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
Reproduce the paper's figures 12, 13 and 14 from this project's own models.

Writes figNN.png and figNN.csv per figure into the output folder. The general-model
passages run over the local cores (--workers) or on a Dask cluster (--scheduler).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from spall_estimator.cli.common import positive_int
from spall_estimator.errors import SpallEstimatorError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    parser.add_argument('--figure', choices=('12', '13', '14', 'all'), required=True)
    parser.add_argument('--out', required=True, metavar='DIR', help='output folder')
    parser.add_argument('--workers', type=positive_int, default=1, metavar='N',
                        help='local processes (default 1)')
    parser.add_argument('--scheduler', metavar='ADDRESS',
                        help='Dask distributed scheduler, e.g. tcp://10.0.0.5:8786')


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    from spall_estimator.reproduction import figures
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise SpallEstimatorError(f'cannot create {out}: {err.strerror}') from err
    wanted = ('12', '13', '14') if args.figure == 'all' else (args.figure,)
    for fig in wanted:
        if fig == '12':
            rows = figures.figure_12(out)
        elif fig == '13':
            rows = figures.figure_13(out, args.workers, args.scheduler)
        else:
            rows = figures.figure_14(out, args.workers, args.scheduler)
        figures.write_csv(out / f'fig{fig}.csv', rows)
        print(f'wrote {out / f"fig{fig}.png"} and {out / f"fig{fig}.csv"} ({len(rows)} rows)')
    return 0
