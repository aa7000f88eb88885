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

"""The two nodes through real topics: end to end, a test publisher, parameters, signals."""

import itertools
import math
import signal
import subprocess
import sys
import time

from conftest import executable, fresh_namespace, REPO, spin_until
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from numpy.testing import assert_allclose
import pytest
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from spall_estimator.estimation.estimator import SpallEstimator
from spall_estimator.nodes.common import frame_message
from spall_estimator.nodes.estimator import _joinable, SPEED_JOIN_SHARE
from spall_estimator.physics.bearing import Bearing
from spall_estimator.simulation.simulator import BearingSimulator
from std_msgs.msg import Float64, Float64MultiArray

pytestmark = pytest.mark.ros
TABLE1 = REPO / 'config' / 'table1.yaml'
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def start(name, env, *extra):
    return subprocess.Popen([str(executable(name)), '--ros-args', '--params-file', str(TABLE1),
                             *extra], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def stop(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        code = proc.wait(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    return code, proc.stdout.read()


def diagnostics_listener(node):
    seen = {}

    def on_diag(msg):
        for st in msg.status:
            seen[st.name] = st
    node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
    return seen


def width_listeners(node, names):
    """Collect each bearing's ``/<name>/spall/width`` [m] into a list per name."""
    widths = {name: [] for name in names}
    for name, got in widths.items():
        node.create_subscription(Float64, f'/{name}/spall/width',
                                 lambda m, got=got: got.append(m.data), 10)
    return widths


def test_simulator_to_estimator_end_to_end(node, ros_env):
    widths, ttis, frames = [], [], []
    node.create_subscription(Float64, 'spall/width', lambda m: widths.append(m.data), 10)
    node.create_subscription(Float64, 'spall/time_to_impact', lambda m: ttis.append(m.data), 100)
    node.create_subscription(Float64MultiArray, 'accel', lambda m: frames.append(m.data[3]), QOS)
    diag = diagnostics_listener(node)
    est = start('estimator', ros_env)
    sim = start('simulator', ros_env, '-p', 'spall.width:=0.002')
    try:
        # 10 s of stream at most (real time): the estimate must be there well before
        assert spin_until(node, lambda: len(widths) >= 5 and len(diag) == 2, 10.0)
        assert spin_until(node, lambda: len(frames) >= 300, 10.0)
    finally:
        sim_code, sim_log = stop(sim)
        est_code, est_log = stop(est)
    assert (sim_code, est_code) == (0, 0), sim_log + est_log
    assert 'Traceback' not in sim_log + est_log
    assert abs(widths[-1] / 2e-3 - 1) < 0.05
    assert all(1e-4 < t < 2e-3 for t in ttis)
    # seq counts up by one a frame, as the format says
    assert np.all(np.diff(frames) == 1)
    status = diag['spall_estimator: Spall estimate']
    assert status.hardware_id == 'bearing'
    values = {kv.key: kv.value for kv in status.values}
    assert abs(float(values['Spall width (mm)']) - 2.0) < 0.1
    # 2 mm lies between health.warn_width (1 mm) and health.error_width (3 mm)
    assert status.level == DiagnosticStatus.WARN
    stream = {kv.key: kv.value for kv in diag['spall_estimator: Input stream'].values}
    assert stream['Dropped frames (seq gaps)'] == '0'


def test_noisy_stream_gets_an_estimate_within_ten_seconds(node, ros_env):
    # white noise of std a third of the impact peak (issue 16): single passages drown, the
    # ensemble of aligned passages must give the width within 10 s of stream
    bearing = Bearing()
    clean = BearingSimulator(bearing, 2e-3, 20.0, bearing.inner_ring_weight).read(102400)
    probe = SpallEstimator(bearing, 51200.0, bearing.inner_ring_weight)
    for k in range(0, clean.size - 1023, 1024):
        probe.process(clean[k:k + 1024], k / 51200.0, 20.0)
    at_d = [int(round(p.t_d * 51200.0)) for p in probe.passes]
    peak = float(np.median([np.abs(clean[i - 1:i + 2]).max() for i in at_d]))
    widths, frames = [], []
    node.create_subscription(Float64, 'spall/width',
                             lambda m: widths.append((m.data, len(frames))), 10)
    node.create_subscription(Float64MultiArray, 'accel', lambda m: frames.append(m.data[3]), QOS)
    diag = diagnostics_listener(node)
    est = start('estimator', ros_env)
    sim = start('simulator', ros_env, '-p', 'spall.width:=0.002', '-p',
                f'noise.std:={peak / 3.0:.6g}')
    try:
        assert spin_until(node, lambda: widths, 14.0)

        def basis():
            st = diag.get('spall_estimator: Spall estimate')
            return st is not None and {kv.key: kv.value for kv in st.values}.get(
                'Estimate basis') == 'ensemble'
        # (the status is published once a second: the next one after the width)
        assert spin_until(node, basis, 3.0)
    finally:
        stop(sim)
        stop(est)
    width, at_frame = widths[0]
    assert at_frame * 1024 / 51200.0 <= 10.0
    assert abs(width / 2e-3 - 1) < 0.05
    values = {kv.key: kv.value for kv in diag['spall_estimator: Spall estimate'].values}
    assert 1.5 < float(values['Impact-to-noise ratio']) < 4.0


def test_estimator_fed_by_a_test_publisher(node, ros_env):
    bearing = Bearing()
    sim = BearingSimulator(bearing, 3e-3, 25.0, bearing.inner_ring_weight)
    # in a namespace of its own: no other test's estimator matches these topics
    ns = fresh_namespace()
    accel = node.create_publisher(Float64MultiArray, f'{ns}/accel', QOS)
    joints = node.create_publisher(JointState, f'{ns}/joint_states', 10)
    widths = []
    width_sub = node.create_subscription(Float64, f'{ns}/spall/width',
                                         lambda m: widths.append(m.data), 10)
    diag = diagnostics_listener(node)
    est = start('estimator', ros_env, '-r', f'__ns:={ns}')
    status = ns.strip('/') + '/spall_estimator: '
    try:
        # every topic matched first: what goes out before its match is lost (a burst gives
        # a width once per 0.25 s block of stream, a few in all)
        assert spin_until(node, lambda: accel.get_subscription_count() > 0
                          and joints.get_subscription_count() > 0
                          and width_sub.get_publisher_count() > 0, 20), \
            (f'not matched in 20 s: accel {accel.get_subscription_count()}, joint_states '
             f'{joints.get_subscription_count()}, spall/width {width_sub.get_publisher_count()}')
        base = 1_000_000_000_000
        frames = sim.frames(2048, 180)
        # 2.4 s of stream at a time, sent faster than real time, until a width arrives:
        # the widths of a burst can all go out before the estimator's publisher has
        # matched this listener (discovery is not mutual at once), and are then lost
        for _ in range(3):
            for frame in itertools.islice(frames, 60):
                t_ns = base + int(round(frame.t0 * 1e9))
                js = JointState()
                js.header.stamp.sec, js.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
                js.name, js.velocity = ['shaft'], [2 * math.pi * 25.0]
                joints.publish(js)
                accel.publish(frame_message(frame.samples, *divmod(t_ns, 1_000_000_000),
                                            frame.sample_rate, frame.seq))
                node.executor_.spin_once(timeout_sec=0.005)
            if spin_until(node, lambda: widths and status + 'Spall estimate' in diag, 10):
                break
        assert widths and status + 'Spall estimate' in diag, \
            f'in 30 s: {len(widths)} widths, statuses {sorted(diag)}'
        # the stream stops: the input status turns STALE within a few seconds
        assert spin_until(node, lambda: diag[status + 'Input stream'].level
                          == DiagnosticStatus.STALE, 8), \
            f"input stream still {diag[status + 'Input stream']} after 8 s"
    finally:
        code, log = stop(est)
    assert code == 0, log
    assert abs(widths[-1] / 3e-3 - 1) < 0.05, widths
    expected = DiagnosticStatus.ERROR if widths[-1] >= 3e-3 else DiagnosticStatus.WARN
    last = diag[status + 'Spall estimate']
    assert last.level == expected, \
        (f'widths {widths}; {last.message!r}, ' +
         ', '.join(f'{kv.key}: {kv.value}' for kv in last.values))


def _call(node, client, request, tries=4, seconds=5.0):
    """
    Call a service, again where no response came.

    A request sent as soon as the service is discovered can lose its response: the server
    may not yet have matched the client's response reader (ros2/rmw_cyclonedds#74,
    ros2/rclcpp#923; seen here once in a full test run, with Fast DDS).
    """
    assert client.wait_for_service(timeout_sec=20)
    for _ in range(tries):
        future = client.call_async(request)
        if spin_until(node, future.done, seconds):
            return future.result()
        client.remove_pending_request(future)
    raise AssertionError(f'no response from {client.srv_name} in {tries} calls')


def set_params(node, target, **values):
    client = node.create_client(SetParameters, f'/{target}/set_parameters')
    req = SetParameters.Request()
    for name, value in values.items():
        name = name.replace('__', '.')
        if isinstance(value, str):
            pv = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=value)
        else:
            pv = ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value)
        req.parameters.append(Parameter(name=name, value=pv))
    # (setting the same values twice, where a response was lost, changes nothing)
    return _call(node, client, req).results


def test_runtime_parameters_accepted_or_refused(node, ros_env):
    est = start('estimator', ros_env)
    try:
        ok = set_params(node, 'spall_estimator', health__warn_width=0.0015, method='cartesian')
        assert all(r.successful for r in ok)
        bad = set_params(node, 'spall_estimator', health__warn_width=0.005)
        assert not bad[0].successful and 'must be below health.error_width' in bad[0].reason
        bad = set_params(node, 'spall_estimator', method='guess')
        assert not bad[0].successful and 'one of polar-exact' in bad[0].reason
        ro = set_params(node, 'spall_estimator', sample_rate=1000.0)
        assert not ro[0].successful  # read-only: needs a restart
        neg = set_params(node, 'spall_estimator', radial_load=-5.0)
        assert not neg[0].successful and 'radial_load' in neg[0].reason
    finally:
        code, log = stop(est)
    assert code == 0, log


@pytest.mark.parametrize('extra, words', [
    (('-p', 'radial_load:=100'), 'radial_load'),
    (('-p', 'bearing.n_balls:=2'), 'bearing.n_balls out of range. Min: 3, Max: 100'),
    (('-p', 'health.warn_width:=0.01'), 'health.warn_width must be below'),
    (('-p', 'colour:=1.0'), "unknown parameter 'colour'"),
])
def test_bad_configuration_refuses_to_start(ros_env, extra, words):
    result = subprocess.run([str(executable('estimator')), '--ros-args', '--params-file',
                             str(TABLE1), *extra], env=ros_env, capture_output=True, text=True,
                            timeout=60)
    assert result.returncode == 2
    assert result.stderr.startswith('spall_estimator: error: ')
    assert words in result.stderr and 'Traceback' not in result.stderr


def test_a_bearing_file_with_a_missing_key_is_refused(ros_env, tmp_path):
    text = TABLE1.read_text().replace('      outer_mass: 9.5', '      # (forgotten)')
    bad = tmp_path / 'bearing.yaml'
    bad.write_text(text)
    result = subprocess.run([str(executable('estimator')), '--ros-args', '--params-file',
                             str(bad)], env=ros_env, capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert "miss 'bearing.outer_mass'" in result.stderr and 'Allowed: in (0' in result.stderr


def get_params(node, target, *names):
    client = node.create_client(GetParameters, f'/{target}/get_parameters')
    values = _call(node, client, GetParameters.Request(names=list(names))).values
    return [v.double_value for v in values]


def test_a_bearing_from_geometry_alone_gets_its_hertz_stiffnesses(node, ros_env):
    # the Case Western 6205 file leaves the stiffnesses and the ball mass to the geometry;
    # the parameters rclpy declares by itself are accepted from the command line too
    from spall_estimator.config import load_config
    path = REPO / 'config' / 'cwru_6205.yaml'
    expected = load_config(path).bearing
    est = subprocess.Popen([str(executable('estimator')), '--ros-args', '--params-file',
                            str(path), '-p', 'start_type_description_service:=false'],
                           env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True)
    try:
        got = get_params(node, 'spall_estimator', 'bearing.inner_contact_stiffness',
                         'bearing.outer_contact_stiffness', 'bearing.ball_mass')
    finally:
        code, log = stop(est)
    assert code == 0, log
    assert_allclose(got, [expected.inner_contact_stiffness, expected.outer_contact_stiffness,
                          expected.ball_mass], rtol=1e-12)
    assert 2.0e10 < got[0] < 3.0e10  # an 8 mm ball: softer than Table 1's 12 mm ones


@pytest.mark.parametrize('name', ['simulator', 'estimator'])
def test_sigterm_ends_cleanly(ros_env, name):
    proc = start(name, ros_env)
    time.sleep(3.0)
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(timeout=20)
    out = proc.stdout.read()
    assert code == 0 and 'Traceback' not in out, out


def _publish_stream(node, prefix, width, frames=60, speed=25.0):
    """Publish a simulated stream to /<prefix>/accel and joint_states, faster than real time."""
    bearing = Bearing()
    sim = BearingSimulator(bearing, width, speed, bearing.inner_ring_weight)
    accel = node.create_publisher(Float64MultiArray, f'/{prefix}/accel', QOS)
    joints = node.create_publisher(JointState, f'/{prefix}/joint_states', 10)
    assert spin_until(node, lambda: accel.get_subscription_count() > 0, 20)
    base = 1_000_000_000_000
    for frame in sim.frames(2048, frames):
        t_ns = base + int(round(frame.t0 * 1e9))
        js = JointState()
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
        js.name, js.velocity = ['shaft'], [2 * math.pi * speed]
        joints.publish(js)
        accel.publish(frame_message(frame.samples, *divmod(t_ns, 1_000_000_000),
                                    frame.sample_rate, frame.seq))
        node.executor_.spin_once(timeout_sec=0.005)


def test_one_process_serves_several_bearings(node, ros_env, tmp_path):
    # two bearings in one estimator process: their own namespaces, parameters (a file
    # section per /<name>/spall_estimator over the shared /** one), hardware_id and
    # diagnostics names an aggregator can group
    site = tmp_path / 'site.yaml'
    site.write_text('/wheel_fr/spall_estimator:\n  ros__parameters:\n'
                    '    hardware_id: front_right_hub\n    health.error_width: 0.0025\n')
    widths = width_listeners(node, ('wheel_fl', 'wheel_fr'))
    diag = diagnostics_listener(node)
    est = start('estimator', ros_env, '--params-file', str(site), '-p',
                'bearings:=[wheel_fl, wheel_fr]')
    try:
        _publish_stream(node, 'wheel_fl', 2e-3)
        _publish_stream(node, 'wheel_fr', 3e-3)
        names = [f'{b}/spall_estimator: {t}' for b in widths
                 for t in ('Input stream', 'Spall estimate')]

        def sized(name):
            st = diag.get(f'{name}/spall_estimator: Spall estimate')
            return st is not None and any(kv.key == 'Spall width (mm)' and kv.value
                                          for kv in st.values)
        # the statuses come once a second: wait for the ones that carry a width
        assert spin_until(node, lambda: all(widths.values()) and all(n in diag for n in names)
                          and all(sized(b) for b in widths), 15)
        errors = get_params(node, 'wheel_fr/spall_estimator', 'health.error_width')
        assert errors == [0.0025]
    finally:
        code, log = stop(est)
    assert code == 0, log
    assert abs(widths['wheel_fl'][-1] / 2e-3 - 1) < 0.05
    assert abs(widths['wheel_fr'][-1] / 3e-3 - 1) < 0.05
    fl = diag['wheel_fl/spall_estimator: Spall estimate']
    fr = diag['wheel_fr/spall_estimator: Spall estimate']
    assert fl.hardware_id == 'wheel_fl' and fr.hardware_id == 'front_right_hub'
    assert diag['wheel_fl/spall_estimator: Input stream'].hardware_id == 'wheel_fl'
    # 2 mm: WARN (warn 1 mm, error 3 mm); 3 mm on the bearing whose error width is 2.5 mm
    assert fl.level == DiagnosticStatus.WARN and fr.level == DiagnosticStatus.ERROR
    assert 'spall_estimator: Spall estimate' not in diag   # no node in the root namespace


@pytest.mark.parametrize('bearings, words', [
    ('[wheel_fl, wheel_fl]', 'names repeat'),
    ('[wheel-fl]', "'wheel-fl' is not a valid name"),
])
def test_bad_bearings_refuse_to_start(ros_env, bearings, words):
    result = subprocess.run([str(executable('estimator')), '--ros-args', '--params-file',
                             str(TABLE1), '-p', f'bearings:={bearings}'], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert words in result.stderr and 'Traceback' not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_every_parameter_file_is_checked(ros_env, tmp_path):
    # rcl keeps the first file's value where a later file gives another type: the node
    # must refuse instead, naming the key and the file
    site = tmp_path / 'site.yaml'
    site.write_text('/**:\n  ros__parameters:\n    radial_load: heavy\n')
    result = subprocess.run([str(executable('estimator')), '--ros-args', '--params-file',
                             str(TABLE1), '--params-file', str(site)], env=ros_env,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert str(site) in result.stderr and "'radial_load' must be a double" in result.stderr


def _dump(node, target, path):
    """Write the node's parameters as ros2 param dump does (nested, under its name)."""
    import yaml
    from rcl_interfaces.srv import ListParameters
    from rclpy.parameter import parameter_value_to_python
    client = node.create_client(ListParameters, f'/{target}/list_parameters')
    names = sorted(_call(node, client, ListParameters.Request()).result.names)
    getter = node.create_client(GetParameters, f'/{target}/get_parameters')
    values = _call(node, getter, GetParameters.Request(names=names)).values
    tree = {}
    for name, value in zip(names, values):
        *parents, leaf = name.split('.')
        branch = tree
        for part in parents:
            branch = branch.setdefault(part, {})
        branch[leaf] = parameter_value_to_python(value)
    path.write_text(yaml.dump({f'/{target}': {'ros__parameters': tree}},
                              default_flow_style=False))
    return {n: parameter_value_to_python(v) for n, v in zip(names, values)}


def test_a_dump_file_restarts_the_node_with_the_same_values(node, ros_env, tmp_path):
    est = start('estimator', ros_env, '-p', 'radial_load:=150.0', '-p', 'method:=cartesian')
    dump = tmp_path / 'dump.yaml'
    try:
        before = _dump(node, 'spall_estimator', dump)
    finally:
        stop(est)
    assert 'start_type_description_service' in before and 'use_sim_time' in before
    assert before['radial_load'] == 150.0
    again = subprocess.Popen([str(executable('estimator')), '--ros-args', '--params-file',
                              str(dump)], env=ros_env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    try:
        after = _dump(node, 'spall_estimator', tmp_path / 'again.yaml')
    finally:
        code, log = stop(again)
    assert code == 0, log
    assert after == before


def test_a_growing_spall_and_a_history_that_survives_sigkill(node, ros_env, tmp_path):
    # the simulator grows a 1.5 mm spall by 50 um/s; the estimator keeps its estimates in
    # history.path, publishes spall/growth_rate (within 10% of the truth), is killed with
    # SIGKILL, and restarted on the same file goes on with the trend where it was
    from spall_estimator.transport.history import read_history
    path = tmp_path / 'history.db'
    rates = []
    node.create_subscription(Float64, 'spall/growth_rate', lambda m: rates.append(m.data), 10)
    diag = diagnostics_listener(node)
    history = ('-p', f'history.path:={path}', '-p', 'trend.seconds:=600.0', '-p',
               'health.error_width:=0.006')
    est = start('estimator', ros_env, *history)
    sim = start('simulator', ros_env, '-p', 'spall.width:=0.0015', '-p',
                'spall.growth_rate:=5e-05')
    try:
        assert spin_until(node, lambda: len(rates) >= 3, 30)
        killed_at = time.time()
        est.kill()
        est.wait(timeout=10)
        rows = read_history(path)
        assert len(rows) > 50
        # at most the last second of estimates is lost
        assert killed_at - rows[-1].stamp_s < 1.5
        before = len(rows)
        rates.clear()
        est = start('estimator', ros_env, *history)
        # the resumed trend publishes its rate before the restarted node has found the
        # simulator's frames (on a loaded machine, seconds): wait for new estimates too
        assert spin_until(node, lambda: len(rates) >= 2 and len(read_history(path)) > before,
                          30)
        status = diag['spall_estimator: Spall estimate']
    finally:
        stop(sim)
        code, log = stop(est)
    assert code == 0, log
    assert f'resumed {before} estimates' in log
    assert_allclose(rates[-1], 5e-5, rtol=0.10)
    values = {kv.key: kv.value for kv in status.values}
    assert_allclose(float(values['Growth rate (mm/h)']), 180.0, rtol=0.10)
    assert float(values['Growth rate low (mm/h)']) <= 180.0 <= float(
        values['Growth rate high (mm/h)'])
    assert float(values['Time to error width (h)']) > 0.0
    assert len(read_history(path)) > before


def test_a_drivetrain_in_two_processes(node, ros_env, tmp_path):
    # one simulator process and one estimator process for two bearings: each bearing's own
    # spall (a file section per /<name>/bearing_simulator) comes out as its width
    site = tmp_path / 'site.yaml'
    site.write_text('/rear/bearing_simulator:\n  ros__parameters:\n    spall.width: 0.003\n'
                    '    seed: 5\n')
    widths = width_listeners(node, ('front', 'rear'))
    diag = diagnostics_listener(node)
    bearings = ('--params-file', str(site), '-p', 'bearings:=[front, rear]')
    est = start('estimator', ros_env, *bearings)
    sim = start('simulator', ros_env, *bearings)
    try:
        assert spin_until(node, lambda: all(len(w) >= 5 for w in widths.values()), 20)
        assert spin_until(node, lambda: 'rear/spall_estimator: Input stream' in diag, 5)
    finally:
        sim_code, sim_log = stop(sim)
        est_code, est_log = stop(est)
    assert (sim_code, est_code) == (0, 0), sim_log + est_log
    assert abs(widths['front'][-1] / 2e-3 - 1) < 0.05
    assert abs(widths['rear'][-1] / 3e-3 - 1) < 0.05
    stream = {kv.key: kv.value for kv in diag['rear/spall_estimator: Input stream'].values}
    assert stream['Dropped frames (seq gaps)'] == '0'
    assert '[front.bearing_simulator]' in sim_log and '[rear.bearing_simulator]' in sim_log


def test_demo_of_a_drivetrain(ros_env):
    # `spall-estimator demo --bearings 3`: three simulated bearings (healthy, 1 mm, 2 mm)
    # through one simulator and one estimator process, a line per bearing
    result = subprocess.run([str(executable('spall-estimator')), 'demo', '--bearings', '3',
                             '--seconds', '4'], env=ros_env, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    lines = {ln.split(':', 1)[0]: ln for ln in result.stdout.splitlines()
             if ln.startswith('bearing_')}
    assert sorted(lines) == ['bearing_1', 'bearing_2', 'bearing_3'], result.stdout
    assert 'simulated 0 mm -> no width' in lines['bearing_1']
    for name, width in (('bearing_2', 1.0), ('bearing_3', 2.0)):
        line = lines[name]
        assert f'simulated {width:g} mm -> ' in line, line
        got = float(line.split(' -> ', 1)[1].split(' mm', 1)[0])
        assert abs(got / width - 1) < 0.02, line
    for line in lines.values():
        assert ', 0 dropped, stream at ' in line, line
        assert float(line.split('stream at ', 1)[1].split(' x', 1)[0]) > 0.0
    assert 'CPU of one core: estimator process' in result.stdout


def test_frames_whose_measured_speed_drifts_join_one_block():
    # a measured speed changes with every joint state: frames within SPEED_JOIN_SHARE of
    # the block's first speed join it (processed at their mean speed), others start anew;
    # a frame without a speed never joins one with a speed
    first = 20.0
    assert _joinable(first * (1 + 0.5 * SPEED_JOIN_SHARE), first)
    assert _joinable(first * (1 - 0.9 * SPEED_JOIN_SHARE), first)
    assert not _joinable(first * (1 + 1.5 * SPEED_JOIN_SHARE), first)
    assert _joinable(None, None)
    assert not _joinable(None, first) and not _joinable(first, None)
    assert _joinable(0.0, 0.0) and not _joinable(1e-9, 0.0)


@pytest.mark.parametrize('hangs', [True, False])
def test_a_teardown_that_hangs_ends_the_process(ros_env, hangs):
    # rclpy's executor once busy-looped in its teardown for ever (SIGINT and SIGTERM
    # unheard): the watchdog ends such a process after TEARDOWN_LIMIT_S with its stacks on
    # stderr and exit code 1; a teardown that finishes cancels it (the process lives on)
    script = (
        'import sys, time\n'
        'import spall_estimator.nodes.common as common\n'
        'common.TEARDOWN_LIMIT_S = 1.0\n'
        'class Executor:\n'
        '    def shutdown(self, timeout_sec=None):\n'
        f'        time.sleep({60.0 if hangs else 0.0})\n'
        'common._teardown(Executor(), [])\n'
        'time.sleep(2.0)\n'
        "print('lived on')\n")
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, '-c', script], env=ros_env, capture_output=True,
                          text=True, timeout=30)
    took = time.monotonic() - t0
    if hangs:
        assert done.returncode == 1, done.stderr
        assert 'in shutdown' in done.stderr and 'lived on' not in done.stdout
        assert took < 20.0
    else:
        assert done.returncode == 0, done.stderr
        assert 'lived on' in done.stdout and 'Timeout' not in done.stderr
