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

"""The estimator node under bad input: it keeps running, drops only the bad data, says so."""

import math
import signal
import subprocess
import time

from conftest import executable, fresh_namespace, REPO
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from spall_estimator.nodes.common import frame_message
from spall_estimator.physics.bearing import Bearing
from spall_estimator.simulation.simulator import BearingSimulator
from std_msgs.msg import Float64, Float64MultiArray, MultiArrayDimension

pytestmark = pytest.mark.ros
QOS = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
B = Bearing()
BASE_NS = 2_000_000_000_000


class Feed:
    """
    A test publisher of frames and joint states, stamped in stream time.

    Its topics are in the namespace ``ns`` (the estimator under test is started there);
    the statuses it keeps are that estimator's, named without the namespace.
    """

    def __init__(self, node, ns):
        self.node = node
        self.accel = node.create_publisher(Float64MultiArray, f'{ns}/accel', QOS)
        self.joints = node.create_publisher(JointState, f'{ns}/joint_states', 50)
        self.sim = BearingSimulator(B, 2e-3, 20.0, B.inner_ring_weight)
        self.seq = 0
        self.widths = []
        self.diag = {}
        self.width_sub = node.create_subscription(Float64, f'{ns}/spall/width',
                                                  lambda m: self.widths.append(m.data), 50)
        prefix = ns.strip('/') + '/'

        def on_diag(msg):
            for st in msg.status:
                if st.name.startswith(prefix):
                    self.diag[st.name[len(prefix):]] = st
        node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)

    def spin(self, seconds=0.0):
        end = time.monotonic() + seconds
        self.node.executor_.spin_once(timeout_sec=0.002)
        while time.monotonic() < end:
            self.node.executor_.spin_once(timeout_sec=0.02)

    def speed(self, t_ns, hz, joint='shaft'):
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        js.name, js.velocity = [joint], [2 * math.pi * hz]
        self.joints.publish(js)

    def good(self, n, hz=20.0, seq_step=1):
        for _ in range(n):
            frame = next(self.frames)
            t_ns = BASE_NS + int(round(frame.t0 * 1e9))
            self.speed(t_ns, hz)
            self.accel.publish(frame_message(frame.samples, *divmod(t_ns, 1_000_000_000),
                                             frame.sample_rate, self.seq))
            self.seq += seq_step
            self.spin()

    def raw(self, data, dims=None, offset=4):
        msg = Float64MultiArray()
        n = len(data) - 4
        msg.layout.dim = dims if dims is not None else [
            MultiArrayDimension(label='channel', size=1, stride=n),
            MultiArrayDimension(label='sample', size=n, stride=n)]
        msg.layout.data_offset = offset
        msg.data = [float(v) for v in data]
        self.accel.publish(msg)
        self.spin()

    def values(self, name):
        return {kv.key: kv.value for kv in self.diag[name].values}


@pytest.fixture
def feed(ros_env, node):
    ns = fresh_namespace()
    proc = subprocess.Popen([str(executable('estimator')), '--ros-args', '--params-file',
                             str(REPO / 'config' / 'table1.yaml'), '-r', f'__ns:={ns}'],
                            env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    f = Feed(node, ns)
    f.frames = f.sim.frames(1024)
    end = time.monotonic() + 30
    # both topics matched before the first message (a joint state sent before its
    # subscription matched is lost, and the frames then read speed_missing), and the
    # estimator's spall/width matched to this listener: the node publishes a width at most
    # once per 0.25 s block, so a burst of 40 frames gives three or four, all lost when they
    # go out before the match (likely why a fresh-clone run had none in 16 s; not proven)
    while (f.accel.get_subscription_count() == 0 or f.joints.get_subscription_count() == 0
           or f.width_sub.get_publisher_count() == 0) and time.monotonic() < end:
        f.spin(0.1)
    f.proc = proc
    yield f
    proc.send_signal(signal.SIGINT)
    f.exit_code = proc.wait(timeout=20)
    f.log = proc.stdout.read()
    assert f.exit_code == 0 and 'Traceback' not in f.log, f.log


def settle(feed):
    feed.spin(1.3)  # one diagnostics period


def settle_for_width(feed, than=0, seconds=15.0):
    """
    Settle, then spin until more than ``than`` widths have arrived (at most ``seconds``).

    The estimator runs in a process of its own: on a loaded machine its widths can arrive
    after the diagnostics period (a fresh-clone run beside other work had none 1.3 s after
    40 frames).
    """
    settle(feed)
    end = time.monotonic() + seconds
    while len(feed.widths) <= than and time.monotonic() < end:
        feed.spin(0.1)


def good_until_width(feed, frames=40, tries=4):
    """
    Send good frames until the estimator's width arrives (``frames`` at a time).

    A width that goes out before the new estimator's publisher has matched the listener is
    lost (volatile; the fixture waits until the listener sees the publisher, which
    discovery does not make mutual at once), and a burst of frames gives only three or
    four: in runs of the whole suite none arrived in 16 s after 40 or 60 frames, three
    times, the last with every test's estimator in a namespace of its own (so not a
    stopping estimator of the previous test).
    """
    for _ in range(tries):
        feed.good(frames)
        settle_for_width(feed, seconds=5.0)
        if feed.widths:
            return


def test_every_kind_of_bad_frame_is_dropped_and_counted(feed):
    good_until_width(feed, frames=60)
    assert feed.widths and abs(feed.widths[-1] / 2e-3 - 1) < 0.05
    n_widths = len(feed.widths)
    stamp = divmod(BASE_NS + 10 ** 10, 1_000_000_000)
    feed.raw([*stamp, 51200.0, 10 ** 6, math.nan] + [0.0] * 9)          # NaN sample
    feed.raw([*stamp, 51200.0, 10 ** 6, math.inf] + [0.0] * 9)          # inf sample
    feed.raw([*stamp, 51200.0, 10 ** 6])                                # empty frame
    feed.raw([*stamp, 51200.0, 10 ** 6, 1.0, 2.0], offset=3)            # wrong data_offset
    feed.raw([*stamp, 51200.0, 10 ** 6, 1.0, 2.0],
             dims=[MultiArrayDimension(label='x', size=2, stride=2)])  # wrong layout
    # bytes that are no message at all (the node takes its frames serialized): cut short
    feed.accel.publish(b'\x00\x01\x00\x00\x02\x00\x00\x00\x08\x00')
    feed.spin()
    settle(feed)
    stream = feed.values('spall_estimator: Input stream')
    assert int(stream['Malformed frames']) == 6
    assert feed.diag['spall_estimator: Input stream'].level == DiagnosticStatus.WARN
    # a frame at another sample rate is dropped and counted
    frame = next(feed.frames)
    t_ns = BASE_NS + int(round(frame.t0 * 1e9))
    feed.accel.publish(frame_message(frame.samples, *divmod(t_ns, 1_000_000_000), 48000.0,
                                     feed.seq))
    feed.seq += 1
    settle(feed)
    assert int(feed.values('spall_estimator: Input stream')['Sample rate mismatches']) == 1
    # good frames again: estimates resume, correct
    feed.good(60)
    settle_for_width(feed, n_widths)
    assert len(feed.widths) > n_widths and abs(feed.widths[-1] / 2e-3 - 1) < 0.05


def test_seq_gaps_repeats_resets_and_odd_sizes(feed):
    feed.good(20)
    feed.seq += 5                      # five frames lost
    feed.good(5)
    feed.seq -= 1                      # a repeat
    feed.good(1)
    feed.seq = 0                       # the source restarts
    feed.good(30)
    settle(feed)
    s = feed.values('spall_estimator: Input stream')
    assert int(s['Dropped frames (seq gaps)']) == 5
    assert int(s['Source restarts']) == 1
    assert int(s['Malformed frames']) >= 1  # the repeat
    # 1-sample frames and one frame of a million samples are processed like any other
    sim = BearingSimulator(B, 2e-3, 20.0, B.inner_ring_weight)
    x = sim.read(10 ** 6 + 200)
    t0 = BASE_NS + 10 ** 11
    feed.speed(t0, 20.0)
    for k in range(200):
        t_ns = t0 + int(round(k / 51200.0 * 1e9))
        feed.accel.publish(frame_message(x[k:k + 1], *divmod(t_ns, 1_000_000_000), 51200.0,
                                         feed.seq))
        feed.seq += 1
        if k % 10 == 0:
            feed.spin(0.05)  # the subscription keeps the last 50: let it drain
    t_ns = t0 + int(round(200 / 51200.0 * 1e9))
    before = len(feed.widths)
    feed.speed(t_ns, 20.0)
    feed.accel.publish(frame_message(x[200:], *divmod(t_ns, 1_000_000_000), 51200.0, feed.seq))
    feed.spin(3.0)
    assert len(feed.widths) > before and abs(feed.widths[-1] / 2e-3 - 1) < 0.05
    s = feed.values('spall_estimator: Input stream')
    assert int(s['Dropped frames (seq gaps)']) == 5


@pytest.mark.parametrize('hz, joint, flag', [
    (0.0, 'shaft', 'speed_out_of_range'),
    (-20.0, 'shaft', 'speed_out_of_range'),
    (1e6, 'shaft', 'speed_out_of_range'),
    (20.0, 'motor', 'joint_missing'),
])
def test_bad_speed_is_reported_and_recovered(feed, hz, joint, flag):
    for _ in range(40):
        frame = next(feed.frames)
        t_ns = BASE_NS + int(round(frame.t0 * 1e9))
        feed.speed(t_ns, hz, joint)
        feed.accel.publish(frame_message(frame.samples, *divmod(t_ns, 1_000_000_000),
                                         frame.sample_rate, feed.seq))
        feed.seq += 1
        # paced (half real time): the node keeps 10 joint states, and a burst that
        # outruns it leaves frames without a joint state of their time (speed_missing)
        feed.spin(0.01)
    settle(feed)
    status = feed.diag['spall_estimator: Spall estimate']
    assert flag in feed.values('spall_estimator: Spall estimate')['Flags']
    assert status.level == DiagnosticStatus.WARN
    assert not feed.widths  # nothing was estimated from frames without a valid speed
    feed.good(60)
    settle_for_width(feed)
    assert feed.widths and abs(feed.widths[-1] / 2e-3 - 1) < 0.05
    assert flag not in feed.values('spall_estimator: Spall estimate')['Flags']


def test_stamps_backwards_and_no_speed_at_all(feed):
    good_until_width(feed)
    assert feed.widths
    # stamps jump back by a second while seq goes on: the stream restarts, nothing breaks
    back = next(feed.frames)
    t_ns = BASE_NS + int(round((back.t0 - 1.0) * 1e9))
    feed.accel.publish(frame_message(back.samples, *divmod(t_ns, 1_000_000_000),
                                     back.sample_rate, feed.seq))
    feed.seq += 1
    feed.spin(0.2)
    # (the restart processes the good frames still pending: they may add a width)
    # frames without any joint state: no speed, nothing estimated, flagged

    def no_speed(count):
        for _ in range(count):
            frame = next(feed.frames)
            t_ns = BASE_NS + int(round(frame.t0 * 1e9)) + 5 * 10 ** 9
            feed.accel.publish(frame_message(frame.samples, *divmod(t_ns, 1_000_000_000),
                                             frame.sample_rate, feed.seq))
            feed.seq += 1
            feed.spin()

    no_speed(1)  # its arrival processes the stamped-back frame (it had a speed)
    settle(feed)
    n = len(feed.widths)
    no_speed(30)
    settle(feed)
    assert 'speed_missing' in feed.values('spall_estimator: Spall estimate')['Flags']
    assert len(feed.widths) == n
    feed.good(60)
    settle_for_width(feed, n)
    assert len(feed.widths) > n and abs(feed.widths[-1] / 2e-3 - 1) < 0.05


def test_problems_are_logged_once_not_flooded(feed):
    stamp = divmod(BASE_NS, 1_000_000_000)
    for _ in range(50):
        feed.raw([*stamp, 51200.0, 10 ** 6, math.nan] + [0.0] * 9)
    settle(feed)
    assert int(feed.values('spall_estimator: Input stream')['Malformed frames']) == 50
    feed.proc.send_signal(signal.SIGINT)
    out = feed.proc.stdout.read()
    feed.proc.wait(timeout=20)
    assert out.count('dropped a malformed frame') == 1
