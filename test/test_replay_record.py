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

"""The replay and record executables against a live graph (localhost, this run's domain)."""

import subprocess

from conftest import executable, simulate_bag, spin_until
import numpy as np
from numpy.testing import assert_array_equal
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from spall_estimator.nodes.common import decode_message, frame_message
from spall_estimator.transport import bags
from spall_estimator.transport import frames as ff
from std_msgs.msg import Float64MultiArray

pytestmark = pytest.mark.ros
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


@pytest.fixture(scope='module')
def sim_bag(tmp_path_factory):
    return simulate_bag(tmp_path_factory.mktemp('replay') / 'bag', 0.002, 0.5, start_stamp=50)


def test_replay_publishes_the_bag(node, sim_bag, ros_env):
    frames, clocks, arrivals = [], [], []

    def on_frame(msg, info):
        frames.append(decode_message(msg))
        # the publisher's write time: the pacing, whenever this node's spin takes the message
        arrivals.append(info['source_timestamp'] * 1e-9)

    node.create_subscription(Float64MultiArray, '/accel', on_frame, QOS)
    node.create_subscription(Clock, '/clock', lambda m: clocks.append(m), QOS)
    proc = subprocess.Popen([str(executable('replay')), '--ros-args', '-p', f'bag:={sim_bag}',
                             '-p', 'rate:=5.0', '-p', 'clock:=true', '-p',
                             'wait_for_subscribers:=1'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert spin_until(node, lambda: len(frames) >= 25, 60), f'got {len(frames)} frames'
        assert proc.wait(timeout=30) == 0
    finally:
        proc.kill()
    expected = [i for i in bags.BagReader(sim_bag).items() if isinstance(i, ff.AccelFrame)]
    assert [f.seq for f in frames] == [f.seq for f in expected]
    for got, want in zip(frames, expected):
        assert got.stamp_ns == want.stamp_ns
        assert_array_equal(got.samples, want.samples)
    assert clocks and clocks[0].clock.sec == 50
    stamps = [c.clock.sec * 1e9 + c.clock.nanosec for c in clocks]
    assert stamps == sorted(stamps)
    # paced at 5x: 0.48 s between the first and the last frame take about 0.096 s
    assert 0.07 < arrivals[-1] - arrivals[0] < 0.4


def test_replay_of_a_missing_bag_fails_in_one_line(ros_env, tmp_path):
    result = subprocess.run([str(executable('replay')), '--ros-args', '-p',
                             f'bag:={tmp_path / "nope"}'], env=ros_env, capture_output=True,
                            text=True, timeout=60)
    assert result.returncode == 2
    assert 'cannot open bag' in result.stderr and 'Traceback' not in result.stderr


def test_record_writes_live_frames(node, ros_env, tmp_path):
    out = tmp_path / 'recorded'
    pub = node.create_publisher(Float64MultiArray, '/accel', QOS)
    proc = subprocess.Popen([str(executable('record')), '--ros-args', '-p', f'bag:={out}',
                             '-p', "topics:=['/accel']", '-p', 'duration:=6.0'], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert spin_until(node, lambda: pub.get_subscription_count() > 0, 30)
        rng = np.random.default_rng(1)
        sent = []
        for k in range(20):
            samples = rng.normal(size=64)
            sent.append(samples)
            pub.publish(frame_message(samples, 10 + k, 0, 51200.0, k))
            node.executor_.spin_once(timeout_sec=0.01)
        assert proc.wait(timeout=30) == 0, proc.stderr.read()
    finally:
        proc.kill()
    got = [i for i in bags.BagReader(out).items() if isinstance(i, ff.AccelFrame)]
    assert [f.seq for f in got] == list(range(20))
    for frame, samples in zip(got, sent):
        assert_array_equal(frame.samples, samples)
