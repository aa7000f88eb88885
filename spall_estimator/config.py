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
Load and validate ROS 2 parameter YAML files without ROS.

The files have the ROS 2 parameter form (``/**:`` or a node name, then
``ros__parameters:``, then nested keys), so the same file configures the
command line, the library and both nodes. Validation is strict: a missing
key, a wrong type (an integer where a double is declared included), an
out-of-range value or an unknown key is a :class:`ConfigError` that names
the key and the allowed range.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path
import re
import sys
from typing import Any, Iterable, Mapping

from spall_estimator.errors import ConfigError
from spall_estimator.parameters import BEARING_PARAMS, DERIVED_BEARING_PARAMS
from spall_estimator.parameters import OPERATING_PARAMS, OPTIONAL_BEARING_DEFAULTS, ParamSpec
from spall_estimator.physics import hertz
from spall_estimator.physics.bearing import Bearing
import yaml

PACKAGE = 'spall_estimator'
DEFAULT_CONFIG_NAME = 'table1.yaml'

#: parameter names of the bearing block mapped to :class:`Bearing` field names
_FIELD_OF = {spec.name: spec.name.split('.', 1)[1] for spec in BEARING_PARAMS}
_FIELD_OF['spall.depth'] = 'spall_depth'
_FIELD_OF['spall.edge_radius'] = 'edge_radius'

#: bearing specs a file may leave out (derived, or with a default)
OPTIONAL_BEARING_PARAMS: tuple[ParamSpec, ...] = tuple(
    s for s in BEARING_PARAMS
    if s.name in DERIVED_BEARING_PARAMS or s.name in OPTIONAL_BEARING_DEFAULTS)
#: bearing specs a file that describes a bearing must give
REQUIRED_BEARING_PARAMS: tuple[ParamSpec, ...] = tuple(
    s for s in BEARING_PARAMS if s not in OPTIONAL_BEARING_PARAMS)


@dataclass(frozen=True)
class Config:
    """
    A validated configuration.

    :param bearing: the bearing description.
    :param shaft_speed: default shaft speed [Hz].
    :param radial_load: default radial load [N].
    :param parameters: every validated parameter by its dotted name.
    :param source: the file it came from, if any.
    :param derived: names of the bearing parameters the file left out and that were
        derived from the others (or took their default).
    """

    bearing: Bearing
    shaft_speed: float
    radial_load: float
    parameters: Mapping[str, Any] = field(repr=False)
    source: Path | None = None
    derived: tuple[str, ...] = ()


def default_config_path() -> Path:
    """
    Locate ``config/table1.yaml``, the default bearing.

    Looks in the source tree (a checkout or an editable install), then under
    ``share/spall_estimator/config`` of the Python prefix (a pip install), then
    in the ament index (a colcon or apt install).

    :returns: the path of the file.
    :raises ConfigError: if no copy can be found.
    """
    candidates = [
        Path(__file__).resolve().parent.parent / 'config' / DEFAULT_CONFIG_NAME,
        Path(sys.prefix) / 'share' / PACKAGE / 'config' / DEFAULT_CONFIG_NAME,
    ]
    try:
        from ament_index_python.packages import get_package_share_directory
        candidates.append(Path(get_package_share_directory(PACKAGE)) / 'config'
                          / DEFAULT_CONFIG_NAME)
    except Exception:  # noqa: B902 - ament_index missing or package not indexed
        pass
    for path in candidates:
        if path.is_file():
            return path
    raise ConfigError(f'cannot find the default configuration {DEFAULT_CONFIG_NAME}; '
                      'pass a file with --config')


def flatten(tree: Mapping[str, Any], prefix: str = '') -> dict[str, Any]:
    """
    Turn nested mappings into dotted keys, as ROS 2 names nested parameters.

    :param tree: nested mapping.
    :param prefix: prefix of every key.
    :returns: ``{'bearing.ball_mass': 0.0065, ...}``.
    """
    out: dict[str, Any] = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            out.update(flatten(value, name + '.'))
        else:
            out[name] = value
    return out


class _ParameterLoader(yaml.SafeLoader):
    """
    YAML's safe loader, reading ``!!python/tuple`` as a list.

    launch_ros writes a launch file's parameter dictionaries into a temporary file with
    ``yaml.dump``, and its lists as tuples: rcl reads them as arrays, and so must we.
    """


_ParameterLoader.add_constructor(
    'tag:yaml.org,2002:python/tuple',
    lambda loader, node: loader.construct_sequence(node))


def _read_yaml(p: Path) -> Mapping[str, Any]:
    try:
        text = p.read_text(encoding='utf-8')
    except FileNotFoundError as err:
        raise ConfigError(f'configuration file {p} does not exist') from err
    except OSError as err:
        raise ConfigError(f'cannot read configuration file {p}: {err.strerror}') from err
    except UnicodeDecodeError as err:
        raise ConfigError(f'configuration file {p} is not UTF-8 text') from err
    try:
        doc = yaml.load(text, Loader=_ParameterLoader)
    except yaml.YAMLError as err:
        where = getattr(err, 'problem_mark', None)
        at = f' at line {where.line + 1}' if where is not None else ''
        raise ConfigError(f'configuration file {p} is not valid YAML{at}') from err
    if not isinstance(doc, Mapping) or not doc:
        raise ConfigError(f"configuration file {p} must map '/**' (or a node name) to "
                          "'ros__parameters'")
    return doc


def parameters_of_file(path: str | Path, node_name: str | None = None) -> dict[str, Any]:
    """
    Read a ROS 2 parameter file into a flat ``{dotted name: value}`` mapping.

    Entries under ``/**`` apply to every node; entries under ``node_name`` (with
    or without a leading slash) override them.

    :param path: the YAML file.
    :param node_name: the node whose entries to merge, if any.
    :returns: the flat mapping.
    :raises ConfigError: if the file is missing, not YAML or not of the ROS 2 form.
    """
    p = Path(path)
    doc = _read_yaml(p)
    merged: dict[str, Any] = {}
    wanted = ['/**']
    if node_name:
        wanted += [node_name, '/' + node_name.lstrip('/')]
    used = False
    for key in wanted:
        if key in doc:
            section = doc[key]
            if not isinstance(section, Mapping) or not isinstance(
                    section.get('ros__parameters'), Mapping):
                raise ConfigError(f"configuration file {p}: '{key}' must hold a "
                                  "'ros__parameters' mapping")
            merged.update(flatten(section['ros__parameters']))
            used = True
    if not used:
        if len(doc) == 1 and node_name is None:
            (key, section), = doc.items()
            if isinstance(section, Mapping) and isinstance(section.get('ros__parameters'),
                                                           Mapping):
                return flatten(section['ros__parameters'])
        raise ConfigError(f"configuration file {p} has no '/**' section"
                          + (f" and no '{node_name}' section" if node_name else ''))
    return merged


def _section_pattern(key: str) -> re.Pattern[str]:
    """Regular expression of a parameter file's node key, with rcl's wildcards."""
    if key in ('/**', '**'):
        return re.compile(r'.*')
    parts = key.strip('/').split('/')
    out = []
    for part in parts:
        if part == '**':
            out.append(r'(/[^/]+)*')
        else:
            out.append('/' + re.escape(part).replace(r'\*', '[^/]*'))
    return re.compile(''.join(out))


def node_parameters_of_file(path: str | Path, fully_qualified_name: str) -> dict[str, Any]:
    """
    Read the entries of a ROS 2 parameter file that apply to one node.

    Every section whose key matches the node's fully qualified name applies, as rcl
    matches them: ``/**``, the exact name (a leading slash optional), and patterns
    with ``*`` (one name token) and ``**`` (any number), later sections overriding
    earlier ones.

    :param path: the YAML file.
    :param fully_qualified_name: the node's name with its namespace, e.g.
        ``/wheel_fl/spall_estimator``.
    :returns: the flat ``{dotted name: value}`` mapping (empty if no section applies).
    :raises ConfigError: if the file is missing, not YAML or not of the ROS 2 form.
    """
    doc = _read_yaml(Path(path))
    merged: dict[str, Any] = {}
    for key, section in doc.items():
        if not isinstance(key, str) or not _section_pattern(key).fullmatch(
                fully_qualified_name):
            continue
        if not isinstance(section, Mapping) or not isinstance(
                section.get('ros__parameters'), Mapping):
            raise ConfigError(f"configuration file {path}: '{key}' must hold a "
                              "'ros__parameters' mapping")
        merged.update(flatten(section['ros__parameters']))
    return merged


def validate(values: Mapping[str, Any], required: Iterable[ParamSpec],
             optional: Iterable[ParamSpec] = (), source: str = 'configuration') -> None:
    """
    Check a flat parameter mapping against specs.

    :param values: ``{dotted name: value}``.
    :param required: specs whose keys must be present.
    :param optional: specs whose keys may be present.
    :param source: what to call the mapping in messages (a file name).
    :raises ConfigError: on the first missing, unknown or invalid key.
    """
    required = tuple(required)
    specs = {s.name: s for s in required + tuple(optional)}
    for name in values:
        if name not in specs:
            known = ', '.join(sorted(specs))
            raise ConfigError(f"{source}: unknown parameter '{name}' (known: {known})")
    for spec in required:
        if spec.name not in values:
            raise ConfigError(f"{source}: missing parameter '{spec.name}' "
                              f'({spec.description} Allowed: {spec.range_text()})')
    for name, value in values.items():
        problem = specs[name].check(_coerce_numeric_string(specs[name], value))
        if problem is not None:
            raise ConfigError(f'{source}: {problem}')


def _coerce_numeric_string(spec: ParamSpec, value: Any) -> Any:
    # YAML 1.1 reads 1e6 (no decimal point) as a string; say so plainly.
    if spec.kind is float and isinstance(value, str):
        try:
            as_float = float(value)
        except ValueError:
            return value
        if math.isfinite(as_float):
            raise ConfigError(
                f"parameter '{spec.name}' must be a double, got the string {value!r}: "
                'YAML needs a decimal point in exponent notation (for example 1.0e6)')
    return value


def derive_bearing_values(values: Mapping[str, Any]) -> tuple[dict[str, Any], tuple[str, ...]]:
    """
    Fill in the bearing parameters a configuration left out.

    ``bearing.poisson_ratio`` defaults to 0.3; the contact stiffnesses follow from the
    geometry by Hertz point-contact theory (:func:`hertz.contact_stiffness`); the ball
    mass is that of a solid ball of ``bearing.density``. A value given explicitly wins.

    :param values: flat mapping holding every key of :data:`REQUIRED_BEARING_PARAMS`.
    :returns: ``(values with every bearing key, names that were filled in)``.
    :raises ConfigError: if the geometry admits no Hertz contact.
    """
    out = dict(values)
    filled = []
    for name, default in OPTIONAL_BEARING_DEFAULTS.items():
        if name not in out:
            out[name] = default
            filled.append(name)
    d, dp = out['bearing.ball_diameter'], out['bearing.pitch_diameter']
    try:
        for race in hertz.RACEWAYS:
            name = f'bearing.{race}_contact_stiffness'
            if name not in out:
                out[name] = hertz.contact_stiffness(
                    d, dp, out[f'bearing.{race}_curvature'], out['bearing.elastic_modulus'],
                    out['bearing.poisson_ratio'], race)
                filled.append(name)
        if 'bearing.ball_mass' not in out:
            out['bearing.ball_mass'] = hertz.ball_mass(d, out['bearing.density'])
            filled.append('bearing.ball_mass')
    except ValueError as err:
        raise ConfigError(f'cannot derive the contact stiffnesses from the geometry: {err}'
                          ) from err
    return out, tuple(filled)


def bearing_from_parameters(values: Mapping[str, Any]) -> Bearing:
    """
    Build a :class:`Bearing` from validated ``bearing.*`` and ``spall.*`` parameters.

    :param values: flat mapping holding every key of :data:`REQUIRED_BEARING_PARAMS`;
        the others are derived (:func:`derive_bearing_values`).
    :returns: the bearing.
    :raises ConfigError: if the combination is non-physical.
    """
    full, _ = derive_bearing_values(values)
    kwargs = {_FIELD_OF[spec.name]: full[spec.name] for spec in BEARING_PARAMS}
    return Bearing(**kwargs)


def load_config(path: str | Path | None = None, node_name: str | None = None,
                optional: Iterable[ParamSpec] = ()) -> Config:
    """
    Load and validate a configuration file.

    :param path: a ROS 2 parameter YAML file; ``config/table1.yaml`` if ``None``.
    :param node_name: node section to merge over ``/**``, if any.
    :param optional: further specs the file may hold (a node's own parameters).
    :returns: the validated configuration.
    :raises ConfigError: naming the key that is missing, unknown or invalid.
    """
    p = default_config_path() if path is None else Path(path)
    values = parameters_of_file(p, node_name)
    validate(values, REQUIRED_BEARING_PARAMS + OPERATING_PARAMS,
             OPTIONAL_BEARING_PARAMS + tuple(optional), source=str(p))
    try:
        full, derived = derive_bearing_values(values)
    except ConfigError as err:
        raise ConfigError(f'{p}: {err}') from err
    bearing = bearing_from_parameters(full)
    return Config(bearing=bearing, shaft_speed=float(values['shaft_speed']),
                  radial_load=float(values['radial_load']), parameters=full, source=p,
                  derived=derived)
