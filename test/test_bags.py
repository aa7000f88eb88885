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

"""Bags: written by the project, read back by it, by rosbags and by the MCAP library."""

import json
import math
import shutil
import subprocess

from conftest import executable
from mcap.reader import make_reader
import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores
from spall_estimator.errors import BagError
from spall_estimator.transport import bags
from spall_estimator.transport import frames as ff

START_NS = 1_700_000_000_123_456_789
RATE = 51200.0
N = 256


def make_frames(count=40):
    rng = np.random.default_rng(4)
    out = []
    for k in range(count):
        t_ns = START_NS + int(round(k * N / RATE * 1e9))
        sec, nsec = ff.split_stamp(t_ns)
        out.append(ff.AccelFrame(sec, nsec, RATE, k, rng.normal(size=N)))
    return out


def write_bag(path, storage='mcap', frames=None):
    frames = make_frames() if frames is None else frames
    with bags.BagWriter(path, storage=storage, truth={'width_m': 0.002}) as writer:
        for k, frame in enumerate(frames):
            writer.write_frame(frame)
            if k % 5 == 0:
                writer.write_speed(frame.stamp_ns, 20.0, 0.1 * k)
    return frames


@pytest.mark.parametrize('storage', bags.STORAGES)
def test_every_sample_stamp_and_seq_survives(tmp_path, storage):
    path = tmp_path / 'bag'
    frames = write_bag(path, storage)
    reader = bags.BagReader(path)
    assert reader.truth == {'width_m': 0.002}
    assert reader.storage == storage
    items = list(reader.items())
    got = [i for i in items if isinstance(i, ff.AccelFrame)]
    speeds = [i for i in items if isinstance(i, bags.SpeedSample)]
    assert reader.damage is None
    assert len(got) == len(frames) and len(speeds) == 8
    for a, b in zip(got, frames):
        assert (a.stamp_sec, a.stamp_nanosec, a.seq, a.sample_rate) == \
            (b.stamp_sec, b.stamp_nanosec, b.seq, b.sample_rate)
        assert_array_equal(a.samples, b.samples)
    assert_allclose([s.shaft_hz for s in speeds], 20.0, rtol=1e-12)
    # time order across topics
    stamps = [i.stamp_ns for i in items]
    assert stamps == sorted(stamps)


def test_rosbags_reads_it_directly(tmp_path):
    path = tmp_path / 'bag'
    frames = write_bag(path)
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(path) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == {
            '/accel': 'std_msgs/msg/Float64MultiArray',
            '/joint_states': 'sensor_msgs/msg/JointState'}
        accel = [c for c in reader.connections if c.topic == '/accel']
        for (conn, stamp, raw), frame in zip(reader.messages(connections=accel), frames):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            assert stamp == frame.stamp_ns
            assert msg.layout.data_offset == 4
            assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == \
                [('channel', 1, N), ('sample', N, N)]
            assert_array_equal(msg.data[4:], frame.samples)
            assert list(msg.data[:4]) == [frame.stamp_sec, frame.stamp_nanosec, RATE,
                                          frame.seq]
        joints = [c for c in reader.connections if c.topic == '/joint_states']
        _, _, raw = next(reader.messages(connections=joints))
        js = store.deserialize_cdr(raw, 'sensor_msgs/msg/JointState')
        assert js.name == ['shaft']
        assert_allclose(js.velocity, [2 * math.pi * 20.0])


def test_mcap_library_reads_it(tmp_path):
    path = tmp_path / 'bag'
    frames = write_bag(path)
    with open(next(path.glob('*.mcap')), 'rb') as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        topics = {ch.topic for ch in summary.channels.values()}
        assert topics == {'/accel', '/joint_states'}
        stamps = [m.log_time for _, ch, m in reader.iter_messages(topics=['/accel'])]
    assert stamps == [f.stamp_ns for f in frames]


def test_metadata_is_version_9(tmp_path):
    import yaml
    path = tmp_path / 'bag'
    write_bag(path)
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 9 and info['storage_identifier'] == 'mcap'
    assert json.loads(info['custom_data'][bags.TRUTH_KEY]) == {'width_m': 0.002}


@pytest.mark.parametrize('storage', bags.STORAGES)
def test_half_damaged_bag_is_read_up_to_the_damage(tmp_path, storage):
    path = tmp_path / 'bag'
    frames = write_bag(path, storage, make_frames(400))
    store = next(p for p in path.iterdir() if p.suffix in ('.mcap', '.db3'))
    blob = store.read_bytes()
    store.write_bytes(blob[:len(blob) // 2])
    reader = bags.BagReader(path)
    got = [i for i in reader.items() if isinstance(i, ff.AccelFrame)]
    assert reader.damage is not None
    assert 0 < len(got) < len(frames)
    for a, b in zip(got, frames):
        assert a.seq == b.seq
        assert_array_equal(a.samples, b.samples)
    if storage == 'mcap':
        # the cut falls half-way: everything before it is recovered, bar the cut message
        assert len(got) >= 0.45 * len(frames)


def test_bad_bags_are_clear_errors(tmp_path):
    with pytest.raises(BagError, match='no bag at'):
        bags.BagReader(tmp_path / 'missing')
    garbage = tmp_path / 'garbage'
    garbage.mkdir()
    (garbage / 'garbage_0.mcap').write_bytes(b'not a bag at all' * 10)
    with pytest.raises(BagError, match='cannot read bag'):
        bags.BagReader(garbage)
    # a bag without /accel
    path = tmp_path / 'speed_only'
    with bags.BagWriter(path):
        pass
    shutil.rmtree(path)
    from rosbags.rosbag2 import Writer
    with Writer(path, version=9) as writer:
        conn = writer.add_connection('/other', 'std_msgs/msg/Float64', typestore=bags.TYPESTORE)
        msg = bags.TYPESTORE.types['std_msgs/msg/Float64'](1.0)
        writer.write(conn, 1, bags.TYPESTORE.serialize_cdr(msg, 'std_msgs/msg/Float64'))
    with pytest.raises(BagError, match=r'has no /accel topic \(topics: /other\)'):
        bags.BagReader(path)
    with pytest.raises(BagError, match='holds std_msgs/msg/Float64, expected'):
        bags.BagReader(path, topic='/other')


def test_malformed_frames_in_a_good_bag_are_reported(tmp_path):
    path = tmp_path / 'bag'
    frames = make_frames(3)
    with bags.BagWriter(path) as writer:
        writer.write_frame(frames[0])
        raw = bags.TYPESTORE.serialize_cdr(bags.frame_message(frames[1]), ff.MSGTYPE)
        msg = bags.TYPESTORE.deserialize_cdr(raw, ff.MSGTYPE)
        msg.layout.data_offset = 3
        writer._writer.write(writer._accel, frames[1].stamp_ns,
                             bags.TYPESTORE.serialize_cdr(msg, ff.MSGTYPE))
        writer.write_frame(frames[2])
    items = list(bags.BagReader(path).items())
    assert [type(i).__name__ for i in items] == ['AccelFrame', 'BadFrame', 'AccelFrame']
    assert 'data_offset must be 4' in items[1].reason


def run_cli(*args):
    return subprocess.run([str(executable('spall-estimator')), *args], capture_output=True,
                          text=True, timeout=300)


def test_simulate_writes_a_bag_with_truth(tmp_path):
    out = tmp_path / 'sim'
    result = run_cli('simulate', '--width', '0.002', '--duration', '0.5', '--out', str(out),
                     '--start-stamp', '100', '--seed', '3', '--noise-std', '0.1')
    assert result.returncode == 0, result.stderr
    reader = bags.BagReader(out)
    assert reader.truth['width_m'] == 0.002 and reader.truth['seed'] == 3
    assert reader.truth['model'] == 'general' and reader.truth['shaft_hz'] == 20.0
    items = list(reader.items())
    accel = [i for i in items if isinstance(i, ff.AccelFrame)]
    speed = [i for i in items if isinstance(i, bags.SpeedSample)]
    assert len(accel) == 25 and [f.seq for f in accel] == list(range(25))
    assert accel[0].stamp_ns == 100_000_000_000
    # consecutive frames: each starts where the previous ended
    for a, b in zip(accel, accel[1:]):
        assert b.stamp_ns - a.stamp_ns == pytest.approx(1024 / 51200.0 * 1e9, abs=1)
    # joint_states at 20 Hz or more, shaft speed 20 Hz
    assert len(speed) >= 10 and all(s.shaft_hz == pytest.approx(20.0) for s in speed)
    # the same command again refuses to overwrite, in one line
    again = run_cli('simulate', '--width', '0.002', '--duration', '0.5', '--out', str(out))
    assert again.returncode == 2 and 'exists already' in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1


def test_simulate_sqlite_and_reduced(tmp_path):
    out = tmp_path / 'sim'
    result = run_cli('simulate', '--width', '0.003', '--duration', '0.2', '--out', str(out),
                     '--storage', 'sqlite3', '--model', 'reduced', '--start-stamp', '0')
    assert result.returncode == 0, result.stderr
    reader = bags.BagReader(out)
    assert reader.storage == 'sqlite3' and reader.truth['model'] == 'reduced'
    assert sum(isinstance(i, ff.AccelFrame) for i in reader.items()) == 10
