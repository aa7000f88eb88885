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
Every value of a bearing, given and derived, with units.

Reads the bearing of a parameter file (default: Table 1) and prints each parameter,
marking those the file left out and that were derived from the geometry (the Hertz
contact stiffnesses, the ball mass) or took their default (Poisson's ratio); then
the equivalent contact stiffness (Eq. 16), the defect frequencies at the configured
speed, and the lower bound (Eq. 14) and floor limit at the configured load. With
--json, one object whose keys are the parameter names without "bearing.".
"""

from __future__ import annotations

import argparse
import json
import math
import re

from spall_estimator.cli.common import add_config_argument, operating_point
from spall_estimator.errors import DomainError
from spall_estimator.parameters import BEARING_PARAMS, OPERATING_PARAMS
from spall_estimator.physics import closed_form as cf
from spall_estimator.physics import hertz


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    add_config_argument(parser)
    parser.add_argument('--json', action='store_true', help='print one JSON object')


def _unit(description: str) -> str:
    found = re.search(r'\[([^\]]+)\]', description)
    return found.group(1) if found else ''


def _key(name: str) -> str:
    return name[len('bearing.'):] if name.startswith('bearing.') else name


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    config, shaft_hz, load = operating_point(args)
    b = config.bearing
    values: dict[str, object] = {}
    units: dict[str, str] = {}
    for spec in BEARING_PARAMS + OPERATING_PARAMS:
        values[_key(spec.name)] = config.parameters[spec.name]
        units[_key(spec.name)] = _unit(spec.description)
    values['shaft_speed'], values['radial_load'] = shaft_hz, load
    derived = [_key(n) for n in config.derived]
    extra: dict[str, tuple[float | None, str, str]] = {
        'equivalent_contact_stiffness': (b.equivalent_stiffness, 'N/m^1.5',
                                         'series stiffness of the two contacts k_e (Eq. 16)'),
    }
    for race in hertz.RACEWAYS:
        k = hertz.contact_stiffness(b.ball_diameter, b.pitch_diameter,
                                    getattr(b, f'{race}_curvature'), b.elastic_modulus,
                                    b.poisson_ratio, race)
        extra[f'{race}_contact_stiffness_from_geometry'] = (
            k, 'N/m^1.5', f'Hertz stiffness of the {race} contact from the geometry')
    extra['ball_mass_from_geometry'] = (hertz.ball_mass(b.ball_diameter, b.density), 'kg',
                                        'mass of a solid ball of the density')
    for name, f in b.characteristic_frequencies(shaft_hz).items():
        label = {'ftf': 'cage (fundamental train)', 'bpfo': 'ball pass, outer race',
                 'bpfi': 'ball pass, inner race', 'bsf': 'ball spin'}[name]
        extra[f'{name}_hz'] = (f, 'Hz', f'{label} frequency at {shaft_hz:g} Hz')
    kin = cf.kinematics(b, shaft_hz, load)
    extra['lower_bound_m'] = (kin.lower_bound(), 'm',
                              'narrowest spall a ball can fall into (Eq. 14)')
    try:
        floor = cf.floor_limit(b, shaft_hz, load)
    except DomainError:
        floor = None
    extra['floor_limit_m'] = (floor, 'm', 'widest spall before the ball reaches the floor '
                              f'of a {b.spall_depth * 1e3:g} mm deep spall')
    for key, (value, unit, _) in extra.items():
        values[key] = value
        units[key] = unit
    if args.json:
        print(json.dumps({**values, 'derived': derived, 'units': units,
                          'config': str(config.source)}))
        return 0
    print(f'Bearing of {config.source}:')
    for spec in BEARING_PARAMS + OPERATING_PARAMS:
        key = _key(spec.name)
        mark = '  (derived)' if key in derived else ''
        print(f'  {spec.name:<34}{_text(values[key]):>14} {units[key]:<10}{mark}')
    print('Derived:')
    for key, (value, unit, what) in extra.items():
        print(f'  {key:<34}{_text(value):>14} {unit:<10} {what}')
    return 0


def _text(value: object) -> str:
    if value is None:
        return 'none'
    if isinstance(value, float):
        return f'{value:.6g}' if math.isfinite(value) else str(value)
    return str(value)
