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
``spall-estimator``: the command line.

Each subcommand is a thin adapter over the ROS-free core. Errors end the
command with one line on stderr and a non-zero exit code (2 for bad usage or
input, 1 for a failure while running), never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import Callable, Sequence

from spall_estimator.errors import SpallEstimatorError

PROG = 'spall-estimator'

#: subcommand -> one-line summary; the module ``spall_estimator.cli.<name>`` (with
#: ``add_arguments`` and ``run``) is imported only when its command runs, so that
#: ``--help`` and the light commands do not pay for numba, the models and rosbags
SUBCOMMANDS: dict[str, str] = {
    'theory': 'Closed-form theory: spall width and time-to-impact by every method of the '
              'paper.',
    'bearing': 'Every value of a bearing, given and derived (Hertz stiffnesses, ball mass, '
               'defect frequencies, limits), with units.',
    'simulate': 'Simulate the bearing and write a rosbag2 bag.',
    'import': "Convert a recording (WAV, CSV, NPY, MAT) into a bag of the project's frames.",
    'estimate': 'Estimate the spall width from a bag or a recording.',
    'demo': 'Run both nodes on the embedded default (Table 1) and report what the '
            'estimator finds.',
    'reproduce': "Reproduce the paper's figures 12, 13 and 14 from this project's own "
                 'models.',
    'report': 'Draw a report of a bag or a recording: passages with A and D, the '
              'times-to-impact, the estimate over time.',
    'sweep': 'Sweep the general model over widths, loads and speeds into one CSV.',
    'trend': "Plot a bearing's estimate history with its growth trend and the projected "
             'error width.',
}
#: module of a subcommand whose name is a Python keyword
_MODULE = {'import': 'import_recording'}


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit code 2."""

    def error(self, message: str) -> None:  # noqa: D102 - argparse API
        self.exit(2, f'{self.prog}: error: {message}\n')


def load_command(name: str):
    """
    Import the module of a subcommand.

    :param name: the subcommand, a key of :data:`SUBCOMMANDS`.
    :returns: the module, with ``add_arguments(parser)`` and ``run(args)``.
    """
    return importlib.import_module(f'spall_estimator.cli.{_MODULE.get(name, name)}')


def build_parser(commands: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """
    Build the argument parser.

    :param commands: the subcommands whose arguments to add (their modules are
        imported); every one if ``None``. The others are listed with their summary.
    :returns: the parser.
    """
    parser = _Parser(prog=PROG, description='Outer-race spall width from bearing vibration '
                     '(Kogan, Bortman and Klein 2017). All values in SI units.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND',
                                parser_class=_Parser)
    for name, summary in SUBCOMMANDS.items():
        if commands is not None and name not in commands:
            sub.add_parser(name, help=summary, description=summary)
            continue
        module = load_command(name)
        p = sub.add_parser(name, help=summary, description=module.__doc__,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(p)
        p.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """
    Run the command line.

    :param argv: arguments without the program name; ``sys.argv[1:]`` if ``None``.
    :returns: the exit code.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    # the subcommand is the first argument that is not an option (the top level has none
    # with a value); only its module is imported
    chosen = next((a for a in argv if not a.startswith('-')), None)
    parser = build_parser([chosen] if chosen in SUBCOMMANDS else [])
    args = parser.parse_args(argv)
    run: Callable[[argparse.Namespace], int] = args.run
    try:
        return run(args)
    except SpallEstimatorError as err:
        print(f'{PROG} {args.command}: error: {err}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'{PROG} {args.command}: interrupted', file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as err:  # noqa: B902 - the last line of defence: one line, no traceback
        print(f'{PROG} {args.command}: internal error: {type(err).__name__}: {err}',
              file=sys.stderr)
        return 1


if __name__ == '__main__':
    sys.exit(main())
