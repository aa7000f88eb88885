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
The launch files through the real ``ros2 launch`` (apt installs; skipped without it).

They need ``ros2`` on PATH and this package in its ament index (a sourced colcon or apt
install); CI has neither, so these run where a ROS user runs them.
"""

import os
import shutil
import signal
import subprocess

from conftest import spin_until
import pytest
from std_msgs.msg import Float64


def _ros2_with_package() -> bool:
    if shutil.which('ros2') is None:
        return False
    found = subprocess.run(['ros2', 'pkg', 'prefix', 'spall_estimator'],
                           capture_output=True, text=True, timeout=60)
    return found.returncode == 0


pytestmark = pytest.mark.skipif(not _ros2_with_package(),
                                reason='needs ros2 on PATH with spall_estimator installed')


def test_drivetrain_launch_splits_the_simulators(node, ros_env, tmp_path):
    # three bearings, two to a simulator process: one estimator process and two
    # simulator processes; each bearing's own spall (its file section) is its width
    site = tmp_path / 'site.yaml'
    share = subprocess.run(['ros2', 'pkg', 'prefix', '--share', 'spall_estimator'],
                           capture_output=True, text=True, check=True).stdout.strip()
    site.write_text(open(os.path.join(share, 'config', 'table1.yaml')).read()
                    + '/rear/bearing_simulator:\n  ros__parameters:\n    spall.width: 0.003\n')
    names = ('left', 'right', 'rear')
    widths = {name: [] for name in names}
    for name, got in widths.items():
        node.create_subscription(Float64, f'/{name}/spall/width',
                                 lambda m, got=got: got.append(m.data), 10)
    launch = subprocess.Popen(
        ['ros2', 'launch', 'spall_estimator', 'drivetrain.launch.py',
         'bearings:=' + ','.join(names), f'params_file:={site}', 'simulate:=true',
         'bearings_per_simulator:=2'],
        env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        start_new_session=True)
    try:
        # the first start after an install compiles the numerical kernels (numba caches
        # them: about a minute, two simulator processes at once on two cores)
        assert spin_until(node, lambda: all(len(w) >= 5 for w in widths.values()), 240)
    finally:
        os.killpg(launch.pid, signal.SIGINT)
        try:
            launch.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(launch.pid, signal.SIGKILL)
            raise
        log = launch.stdout.read()
    assert abs(widths['left'][-1] / 2e-3 - 1) < 0.05, log
    assert abs(widths['right'][-1] / 2e-3 - 1) < 0.05, log
    assert abs(widths['rear'][-1] / 3e-3 - 1) < 0.05, log
    # launch names each process it starts: one estimator, two simulators
    started = [line for line in log.splitlines() if 'process started with pid' in line]
    assert sum('[estimator-' in line for line in started) == 1, log
    assert sum('[simulator-' in line for line in started) == 2, log


def test_drivetrain_launch_refuses_a_bad_split(ros_env):
    out = subprocess.run(['ros2', 'launch', 'spall_estimator', 'drivetrain.launch.py',
                          'simulate:=true', 'bearings_per_simulator:=0'],
                         env=ros_env, capture_output=True, text=True, timeout=60)
    assert out.returncode != 0
    assert 'bearings_per_simulator' in out.stdout + out.stderr
