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
Test fixtures shared by the whole suite.

This is the one place where the tests keep ROS 2 on this machine: every DDS
participant a test starts (in process or as a subprocess) uses
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a domain id of this test run's
own, so no traffic leaves the host and parallel runs do not see each other.
"""

import itertools
import os
from pathlib import Path
import subprocess
import sys
import time

import pytest

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(os.getpid() % 100 + 1))

REPO = Path(__file__).resolve().parent.parent


def executable(name: str) -> Path:
    """Return the installed executable ``name`` (``lib/spall_estimator`` as ROS puts it)."""
    path = Path(sys.prefix) / 'lib' / 'spall_estimator' / name
    if not path.is_file():
        pytest.fail(f'{name} is not installed at {path}: run scripts/setup.sh')
    return path


_NAMESPACES = itertools.count()


def fresh_namespace() -> str:
    """
    Give a ROS namespace no other test of this run uses.

    A node started in it matches only this test's endpoints: the previous test's estimator,
    still known to discovery while it stops, can neither satisfy a wait for a publisher
    nor put its statuses into this test's diagnostics.
    """
    return f'/t{os.getpid()}_{next(_NAMESPACES)}'


@pytest.fixture
def ros_env():
    """Environment for subprocesses that speak ROS: localhost only, this run's domain."""
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


@pytest.fixture(scope='session')
def table1():
    """Load the default (Table 1) configuration."""
    from spall_estimator.config import load_config
    return load_config()


@pytest.fixture
def node():
    """Give a test its own rclpy context and a peer node, spun by its ``executor_``."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    context = rclpy.Context()
    rclpy.init(context=context)
    n = rclpy.create_node('spall_test_peer', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(n)
    n.executor_ = executor
    yield n
    n.destroy_node()
    rclpy.shutdown(context=context)


def spin_until(node, done, timeout):
    """Spin the test node until the predicate holds or the timeout [s] passes."""
    end = time.monotonic() + timeout
    while time.monotonic() < end and not done():
        node.executor_.spin_once(timeout_sec=0.05)
    return done()


def simulate_bag(out: Path, width: float, duration: float, start_stamp: float = 0.0) -> Path:
    """Write a bag with the installed ``spall-estimator simulate``; fail the test if it fails."""
    result = subprocess.run([str(executable('spall-estimator')), 'simulate', '--width',
                             str(width), '--duration', str(duration), '--out', str(out),
                             '--start-stamp', str(start_stamp), '--quiet'],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return out
