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
Closed-form theory: spall width and time-to-impact by every method of the paper.

Give a spall width (--width, m) to get its time-to-impact, or a
time-to-impact B to C (--tti, s) to get the width. Shaft speed and radial
load default to the configuration (Table 1: 20 Hz and the inner ring's
weight).
"""

from __future__ import annotations

import argparse
import json
import math

from spall_estimator.cli.common import add_config_argument, operating_point, positive_float
from spall_estimator.errors import DomainError
from spall_estimator.physics import closed_form as cf


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    what = parser.add_mutually_exclusive_group(required=True)
    what.add_argument('--width', type=positive_float, metavar='M',
                      help='spall width [m], for example 0.002')
    what.add_argument('--tti', type=positive_float, metavar='S',
                      help='time-to-impact, disconnection to impact [s]')
    add_config_argument(parser)
    parser.add_argument('--method', choices=cf.METHODS, default='polar',
                        help='the method reported as width_m/tti_s (default: polar)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def _evaluate(args: argparse.Namespace, bearing, shaft_hz: float, load: float,
              method: str) -> tuple[float, float]:
    if args.width is not None:
        return args.width, float(cf.tti_from_width(bearing, args.width, shaft_hz, load, method))
    return float(cf.width_from_tti(bearing, args.tti, shaft_hz, load, method)), args.tti


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    config, shaft_hz, load = operating_point(args)
    bearing = config.bearing
    kin = cf.kinematics(bearing, shaft_hz, load)
    width, tti = _evaluate(args, bearing, shaft_hz, load, args.method)
    table: dict[str, dict[str, float | str | None]] = {}
    for method in cf.METHODS:
        try:
            w, t = _evaluate(args, bearing, shaft_hz, load, method)
            table[method] = {'width_m': w, 'tti_s': t,
                             'shaft_angle_rad': cf.tti_to_shaft_angle(t, shaft_hz),
                             'error': None}
        except DomainError as err:
            table[method] = {'width_m': None, 'tti_s': None, 'shaft_angle_rad': None,
                             'error': str(err)}
    try:
        t_floor = kin.floor_time()
        w_floor = cf.floor_limit(bearing, shaft_hz, load)
    except DomainError:
        t_floor = w_floor = math.nan
    result = {
        'width_m': width, 'tti_s': tti, 'method': args.method,
        'shaft_hz': shaft_hz, 'load_n': load, 'delta_m': kin.delta,
        'lower_bound_m': kin.lower_bound(),
        'cage_speed_rad_s': kin.cage_speed,
        'bpfo_hz': bearing.ball_pass_frequency_outer(shaft_hz),
        'disconnection_time_s': kin.disconnection_time(),
        'floor_time_s': t_floor, 'floor_limit_m': w_floor,
        'spall_depth_m': bearing.spall_depth,
        'min_edge_acceleration_m_s2': cf.min_edge_acceleration(bearing, shaft_hz),
        'methods': table,
        'config': str(config.source),
    }
    if args.json:
        print(json.dumps(result, allow_nan=False if math.isfinite(t_floor) else True))
        return 0
    g = bearing.gravity if bearing.gravity > 0 else 9.80665
    print(f'Operating point: shaft {shaft_hz:g} Hz, radial load {load:g} N '
          f'(config {config.source})')
    print(f'  cage speed {kin.cage_speed:.4f} rad/s, BPFO {result["bpfo_hz"]:.3f} Hz, '
          f'delta {kin.delta * 1e6:.4f} um, lower bound (Eq. 14) '
          f'{kin.lower_bound() * 1e3:.4f} mm')
    print(f'  disconnection time (Eq. 4) {kin.disconnection_time() * 1e6:.3f} us, '
          f'min edge acceleration (Eq. 2) {result["min_edge_acceleration_m_s2"] / g:.2f} g')
    print(f'  spall depth {bearing.spall_depth * 1e3:g} mm: floor reached after '
          f'{t_floor * 1e3:.4f} ms, widest spall before the floor {w_floor * 1e3:.4f} mm')
    given = (f'width {args.width * 1e3:g} mm' if args.width is not None
             else f'time-to-impact {args.tti * 1e3:g} ms')
    print(f'Given {given}:')
    print(f'  {"method":<18}{"width [mm]":>12}{"tti [ms]":>12}{"angle [pi rad]":>16}')
    for method, row in table.items():
        mark = '*' if method == args.method else ' '
        if row['error'] is not None:
            print(f' {mark}{method:<18}  out of domain: {row["error"]}')
            continue
        print(f' {mark}{method:<18}{row["width_m"] * 1e3:>12.4f}{row["tti_s"] * 1e3:>12.4f}'
              f'{row["shaft_angle_rad"] / math.pi:>16.5f}')
    return 0
