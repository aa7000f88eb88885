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

"""The YAML loader: the ROS 2 parameter form, strict validation, one clear error."""

from pathlib import Path

import pytest
from spall_estimator.config import default_config_path, load_config, parameters_of_file
from spall_estimator.errors import ConfigError
from spall_estimator.physics.bearing import Bearing

TABLE1_TEXT = default_config_path().read_text()


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / 'params.yaml'
    path.write_text(text)
    return path


def test_default_config_is_table1(table1):
    assert table1.bearing == Bearing()
    assert table1.source == default_config_path()
    assert table1.parameters['bearing.n_balls'] == 9


def test_file_has_the_ros2_parameter_form():
    flat = parameters_of_file(default_config_path())
    assert 'bearing.pitch_diameter' in flat and 'spall.depth' in flat
    # every double is written with a decimal point, so ROS declares it a double
    for name, value in flat.items():
        assert isinstance(value, (float, int)) and not isinstance(value, bool), name
        if name != 'bearing.n_balls':
            assert isinstance(value, float), name


def test_node_section_overrides_all_nodes(tmp_path):
    text = TABLE1_TEXT + 'spall_estimator:\n  ros__parameters:\n    shaft_speed: 35.0\n'
    cfg = load_config(write(tmp_path, text), node_name='spall_estimator')
    assert cfg.shaft_speed == 35.0
    assert load_config(write(tmp_path, text)).shaft_speed == 20.0


@pytest.mark.parametrize('old, new, message', [
    ('outer_mass: 9.5', '',
     "missing parameter 'bearing.outer_mass'"),
    ('ball_mass: 0.0065', 'ball_mass: heavy', "'bearing.ball_mass' must be a double"),
    ('outer_mass: 9.5', 'outer_mass: 9', r'write it with a decimal point: 9\.0'),
    ('n_balls: 9', 'n_balls: 9.0', "'bearing.n_balls' must be an integer"),
    ('n_balls: 9', 'n_balls: 1', r"'bearing.n_balls' = 1 is out of range: it must be in \[3"),
    ('ball_mass: 0.0065', 'ball_mass: -0.0065', r'out of range: it must be in \(0'),
    ('gravity: 9.81', 'gravity: 9.81\n      colour: 1.0', "unknown parameter 'bearing.colour'"),
    ('pedestal_stiffness: 1.0e+6', 'pedestal_stiffness: 1e6', 'decimal point in exponent'),
    ('ball_diameter: 0.012', 'ball_diameter: 0.07', 'must be smaller than'),
    ('radial_load: 140.9697', 'radial_load: .nan', "'radial_load' must be finite"),
])
def test_bad_files_name_the_key(tmp_path, old, new, message):
    assert old in TABLE1_TEXT
    with pytest.raises(ConfigError, match=message):
        load_config(write(tmp_path, TABLE1_TEXT.replace(old, new)))


@pytest.mark.parametrize('text, message', [
    ('a: [1, 2\n', 'not valid YAML at line'),
    ('- 1\n- 2\n', "must map '/\\*\\*'"),
    ('/**:\n  parameters: {}\n', "'ros__parameters' mapping"),
])
def test_malformed_files(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_config(write(tmp_path, text))


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match='does not exist'):
        load_config(tmp_path / 'nope.yaml')


def test_launch_ros_parameter_files_are_read(tmp_path):
    # launch_ros dumps a launch file's parameter dictionaries with yaml.dump, lists as
    # tuples (!!python/tuple); rcl reads them as arrays, so must the strict loader
    import yaml
    from spall_estimator.config import node_parameters_of_file
    path = write(tmp_path, yaml.dump({'/**': {'ros__parameters': {
        'bearings': ('wheel_fl', 'wheel_fr'), 'shaft_speed': 25.0}}}))
    assert '!!python/tuple' in path.read_text()
    values = node_parameters_of_file(path, '/spall_estimator')
    assert values == {'bearings': ['wheel_fl', 'wheel_fr'], 'shaft_speed': 25.0}
    # other Python tags stay refused
    path.write_text("/**:\n  ros__parameters:\n    x: !!python/object:os.system 'ls'\n")
    with pytest.raises(ConfigError, match='not valid YAML'):
        node_parameters_of_file(path, '/spall_estimator')
