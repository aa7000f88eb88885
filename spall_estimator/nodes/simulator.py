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
``simulator``: the bearing simulator node (``bearing_simulator``).

Publishes ``accel`` (outer-ring vertical acceleration as frames, the project's frame
format, reliable, depth 50) and ``joint_states`` (joint ``shaft``, rad/s, 20 Hz) from
the general or reduced model. ``shaft_speed``, ``radial_load``, ``spall.width`` and
``noise.std`` may change at run time and take effect from the next frame.

    ros2 run spall_estimator simulator --ros-args --params-file config/table1.yaml
    ros2 run spall_estimator simulator --ros-args -p "bearings:=[wheel_fl, wheel_fr]"
        --params-file config/table1.yaml

The second simulates two bearings in one process, one node each in its own namespace
(``/wheel_fl/accel``, ...), each with its own parameters (``/<name>/bearing_simulator``
sections of a parameter file; ``/**`` shared) and ``hardware_id``.
"""

from __future__ import annotations

import dataclasses
import math
import time

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from spall_estimator.config import bearing_from_parameters
from spall_estimator.nodes.common import check_update, declare_bearing_node, frame_message
from spall_estimator.nodes.common import Placement
from spall_estimator.nodes.common import spin_node
from spall_estimator.parameters import OPERATING_PARAMS, SIMULATOR_DEFAULTS, SIMULATOR_PARAMS
from spall_estimator.simulation.sensor import sensor_options
from spall_estimator.simulation.shaft import ShaftSchedule
from spall_estimator.simulation.simulator import BearingSimulator
from spall_estimator.transport import frames as ff
from std_msgs.msg import Float64MultiArray

SPEED_RATE_HZ = 20.0
RUNTIME = ('shaft_speed', 'radial_load', 'spall.width', 'spall.growth_rate', 'noise.std')


class BearingSimulatorNode(Node):
    """
    Streams simulated outer-ring acceleration and shaft speed.

    :param place: where the node lives in a process simulating several bearings (its
        namespace, arguments and parameter files; ``hardware_id`` defaults to the
        bearing's name); ``None`` for the one node of the process, as started.
    """

    def __init__(self, place: Placement | None = None) -> None:
        place = place or Placement.as_started('bearing_simulator')
        super().__init__(place.node_name, **place.node_kwargs())
        self.cfg = declare_bearing_node(self, SIMULATOR_PARAMS, place.defaults(SIMULATOR_DEFAULTS),
                                        place.params_files)
        bearing = bearing_from_parameters(self.cfg)
        c = self.cfg
        self.sim = BearingSimulator(bearing, c['spall.width'], c['shaft_speed'],
                                    c['radial_load'], model=c['model'],
                                    sample_rate=c['sample_rate'],
                                    sensor=sensor_options(c),
                                    seed=c['seed'])
        self.sim.set_growth(c['spall.growth_rate'])
        self._pending: dict[str, float] = {}
        self.add_on_set_parameters_callback(self._on_set)
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.create_publisher(Float64MultiArray, 'accel', qos)
        self.joint_pub = self.create_publisher(JointState, 'joint_states', 10)
        self._frames = self.sim.frames(c['frame_size'])
        # the first frame compiles the model (or loads numba's cache): make it before the
        # clock starts, so real-time pacing does not begin behind and burst
        self._first = next(self._frames)
        self._start_ns = self.get_clock().now().nanoseconds
        self._start_wall = time.monotonic()
        self._shaft = ShaftSchedule(SPEED_RATE_HZ)
        self.published = 0
        self.create_timer(0.002, self._tick)
        self.get_logger().info(
            f"simulating {c['model']} model, spall {c['spall.width'] * 1e3:g} mm, "
            f"{c['shaft_speed']:g} Hz, {c['radial_load']:g} N, {c['sample_rate']:g} Hz in "
            f"frames of {c['frame_size']}{'' if c['realtime'] else ', as fast as possible'}")

    def _on_set(self, params) -> SetParametersResult:
        problem = check_update(SIMULATOR_PARAMS + OPERATING_PARAMS, params)
        if problem is not None:
            return SetParametersResult(successful=False, reason=problem)
        for p in params:
            if p.name in RUNTIME:
                self._pending[p.name] = float(p.value)
        return SetParametersResult(successful=True)

    def _apply_pending(self) -> None:
        if not self._pending:
            return
        pend, self._pending = self._pending, {}
        if 'noise.std' in pend:
            self.sim.sensor = dataclasses.replace(self.sim.sensor,
                                                  noise_std=pend['noise.std'])
        if any(k in pend for k in ('shaft_speed', 'radial_load', 'spall.width')):
            self.sim.set_operating_point(pend.get('shaft_speed'), pend.get('radial_load'),
                                         pend.get('spall.width'))
        if 'spall.growth_rate' in pend:
            self.sim.set_growth(pend['spall.growth_rate'])
        self.get_logger().info(f'applied {pend} from this frame on')

    def _tick(self) -> None:
        budget = time.monotonic() + 0.05
        while time.monotonic() < budget:
            if self.cfg['realtime']:
                # a frame goes out once its last sample is in the past, as from a DAQ
                frame_end = self.sim.time if self._first is not None else \
                    self.sim.time + self.cfg['frame_size'] / self.sim.sample_rate
                if frame_end > time.monotonic() - self._start_wall:
                    return
            self._apply_pending()
            if self._first is not None:
                frame, self._first = self._first, None
            else:
                frame = next(self._frames)
            t_ns = self._start_ns + int(round(frame.t0 * 1e9))
            sec, nsec = ff.split_stamp(t_ns)
            self.pub.publish(frame_message(frame.samples, sec, nsec, frame.sample_rate,
                                           frame.seq))
            self.published += 1
            end = frame.t0 + frame.samples.size / frame.sample_rate
            for t, angle in self._shaft.due(end, frame.shaft_hz):
                js = JointState()
                s_sec, s_nsec = ff.split_stamp(self._start_ns + int(round(t * 1e9)))
                js.header.stamp.sec, js.header.stamp.nanosec = s_sec, s_nsec
                js.name = ['shaft']
                js.position = [angle]
                js.velocity = [2.0 * math.pi * frame.shaft_hz]
                self.joint_pub.publish(js)


def main(args=None) -> int:
    """Run the simulator node (or one per name of ``bearings``) until shutdown."""
    return spin_node(BearingSimulatorNode, args, name='bearing_simulator', bearings=True)


if __name__ == '__main__':
    raise SystemExit(main())
