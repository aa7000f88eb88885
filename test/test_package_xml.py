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

"""package.xml lists every run dependency the code imports, so rosdep installs them all."""

import ast
from pathlib import Path
import sys
import xml.etree.ElementTree as ET

from conftest import REPO

#: imported top-level module -> its rosdep key
ROSDEP = {
    'rclpy': 'rclpy', 'rcl_interfaces': 'rcl_interfaces', 'std_msgs': 'std_msgs',
    'sensor_msgs': 'sensor_msgs', 'diagnostic_msgs': 'diagnostic_msgs',
    'rosgraph_msgs': 'rosgraph_msgs', 'builtin_interfaces': 'builtin_interfaces',
    'ament_index_python': 'ament_index_python', 'launch': 'launch', 'launch_ros': 'launch_ros',
    'numpy': 'python3-numpy', 'scipy': 'python3-scipy', 'numba': 'python3-numba',
    'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
    'rosbags': 'python3-rosbags-pip',
}
#: imported only on request, with a message when missing (README, Dependencies)
OPTIONAL = {'dask', 'distributed'}


def _imports():
    found = {}
    files = sorted((REPO / 'spall_estimator').rglob('*.py')) + sorted(
        (REPO / 'launch').glob('*.py'))
    for path in files:
        for n in ast.walk(ast.parse(path.read_text(), str(path))):
            names = []
            if isinstance(n, ast.Import):
                names = [a.name for a in n.names]
            elif isinstance(n, ast.ImportFrom) and n.level == 0 and n.module:
                names = [n.module]
            for name in names:
                top = name.split('.')[0]
                if top not in sys.stdlib_module_names and top != 'spall_estimator':
                    found.setdefault(top, Path(path).relative_to(REPO))
    return found


def _exec_depends():
    root = ET.parse(REPO / 'package.xml').getroot()
    return {e.text.strip() for tag in ('exec_depend', 'depend') for e in root.iter(tag)}


def test_every_import_is_a_run_dependency():
    declared = _exec_depends()
    for module, where in _imports().items():
        if module in OPTIONAL:
            continue
        assert module in ROSDEP, f'{module} (imported in {where}) has no rosdep key here'
        assert ROSDEP[module] in declared, \
            f'{module} (imported in {where}) needs <exec_depend>{ROSDEP[module]}</exec_depend>'


def test_no_run_dependency_is_left_unused():
    used = {ROSDEP[m] for m in _imports() if m in ROSDEP}
    assert _exec_depends() - used == set()
