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
import sys
from typing import Callable, Sequence

from spall_estimator.cli import demo, estimate, report, reproduce, simulate, sweep, theory
from spall_estimator.errors import SpallEstimatorError

PROG = 'spall-estimator'

#: subcommand name -> (module with ``add_arguments`` and ``run``)
SUBCOMMANDS: dict[str, object] = {
    'theory': theory,
    'simulate': simulate,
    'estimate': estimate,
    'demo': demo,
    'reproduce': reproduce,
    'report': report,
    'sweep': sweep,
}


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line and exit code 2."""

    def error(self, message: str) -> None:  # noqa: D102 - argparse API
        self.exit(2, f'{self.prog}: error: {message}\n')


def build_parser() -> argparse.ArgumentParser:
    """
    Build the argument parser with every subcommand.

    :returns: the parser.
    """
    parser = _Parser(prog=PROG, description='Outer-race spall width from bearing vibration '
                     '(Kogan, Bortman and Klein 2017). All values in SI units.')
    sub = parser.add_subparsers(dest='command', required=True, metavar='COMMAND',
                                parser_class=_Parser)
    for name, module in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=module.__doc__.strip().splitlines()[0],
                           description=module.__doc__)
        module.add_arguments(p)
        p.set_defaults(run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """
    Run the command line.

    :param argv: arguments without the program name; ``sys.argv[1:]`` if ``None``.
    :returns: the exit code.
    """
    parser = build_parser()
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
