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

"""The package builds with colcon as a ROS user builds it, and installs where ROS looks."""

import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys

from conftest import REPO
import pytest

IGNORE = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', '__pycache__',
                                '*.egg-info', '.pytest_cache')


@pytest.fixture(scope='module')
def colcon_install(tmp_path_factory):
    colcon = Path(sys.prefix) / 'bin' / 'colcon'
    if not colcon.is_file():
        pytest.fail('colcon is not installed in this environment: run scripts/setup.sh')
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(REPO, ws / 'src' / 'spall_estimator', ignore=IGNORE)
    result = subprocess.run([str(colcon), 'build', '--base-paths', 'src'], cwd=ws,
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    return ws / 'install' / 'spall_estimator'


def test_files_land_where_ros_looks(colcon_install):
    prefix = colcon_install
    share = prefix / 'share' / 'spall_estimator'
    assert (prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
            / 'spall_estimator').is_file()
    assert (share / 'package.xml').read_text() == (REPO / 'package.xml').read_text()
    for path in (REPO / 'config').glob('*.yaml'):
        assert (share / 'config' / path.name).read_text() == path.read_text()
    launch_files = sorted(p.name for p in (REPO / 'launch').glob('*.launch.py'))
    assert launch_files, 'the package must ship a launch file'
    assert sorted(p.name for p in (share / 'launch').glob('*.launch.py')) == launch_files
    setup_py = (REPO / 'setup.py').read_text()
    scripts = [line.split('=')[0].strip().strip("'") for line in setup_py.splitlines()
               if '= spall_estimator.' in line]
    assert 'spall-estimator' in scripts
    for name in scripts:
        exe = prefix / 'lib' / 'spall_estimator' / name
        assert exe.is_file() and os.access(exe, os.X_OK), name


def test_installed_command_runs_from_the_install_space(colcon_install):
    prefix = colcon_install
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = dict(os.environ, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    result = subprocess.run(
        [sys.executable, str(prefix / 'lib' / 'spall_estimator' / 'spall-estimator'),
         'theory', '--width', '0.002', '--json'],
        capture_output=True, text=True, env=env, cwd=prefix, timeout=120)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    # the installed copy, and the config from the install's share directory
    assert out['config'] == str(prefix / 'share' / 'spall_estimator' / 'config'
                                / 'table1.yaml')
    assert abs(out['tti_s'] - 0.655e-3) < 0.0005e-3


@pytest.mark.ros
def test_colcon_built_nodes_start_and_answer(colcon_install, node, ros_env):
    from conftest import spin_until
    from diagnostic_msgs.msg import DiagnosticArray
    prefix = colcon_install
    site = next((prefix / 'lib').glob('python3*/site-packages'))
    env = dict(ros_env, PYTHONPATH=str(site), AMENT_PREFIX_PATH=str(prefix))
    seen = []
    node.create_subscription(DiagnosticArray, '/diagnostics',
                             lambda m: seen.extend(s.hardware_id for s in m.status), 10)
    exe = prefix / 'lib' / 'spall_estimator' / 'estimator'
    config = prefix / 'share' / 'spall_estimator' / 'config' / 'table1.yaml'
    proc = subprocess.Popen([sys.executable, str(exe), '--ros-args', '--params-file',
                             str(config), '-p', 'hardware_id:=colcon_check'], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert spin_until(node, lambda: 'colcon_check' in seen, 60)
    finally:
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=20)
    assert code == 0, proc.stdout.read()
    bad = subprocess.run([sys.executable, str(prefix / 'lib' / 'spall_estimator' / 'simulator'),
                          '--ros-args', '-p', 'frame_size:=0'], env=env, capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and 'frame_size' in bad.stderr
