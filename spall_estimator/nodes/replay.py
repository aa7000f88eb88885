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
``replay``: publish a bag's topics into a live graph, with their recorded types.

For installs without ``ros2 bag play``. Messages are published as their recorded
CDR bytes, paced by their bag timestamps divided by ``rate``; with ``clock`` the
node also publishes ``/clock`` so nodes can run with ``use_sim_time``.

    ros2 run spall_estimator replay --ros-args -p bag:=PATH [-p rate:=2.0] [-p loop:=true]
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosgraph_msgs.msg import Clock
from spall_estimator.errors import BagError
from spall_estimator.nodes.common import declare, message_class, spin_node
from spall_estimator.parameters import ParamSpec

PARAMS = (
    ParamSpec('bag', str, 'Path of the rosbag2 bag to replay (a directory) [path].',
              read_only=True),
    ParamSpec('rate', float, 'Replay speed relative to the recording [1]; 2.0 is twice as '
              'fast.', minimum=0.0, maximum=1e4, exclusive_minimum=True, read_only=True),
    ParamSpec('loop', bool, 'Start again at the end of the bag [bool].', read_only=True),
    ParamSpec('clock', bool, 'Publish /clock from the bag timestamps, for use_sim_time '
              '[bool].', read_only=True),
    ParamSpec('wait_for_subscribers', int, 'Wait until this many subscribers see the first '
              'topic before starting, at most 10 s [1].', minimum=0, maximum=1000,
              read_only=True),
)
DEFAULTS = {'bag': '', 'rate': 1.0, 'loop': False, 'clock': False, 'wait_for_subscribers': 0}
#: longest wait at the end of the bag for the subscribers to acknowledge what was sent [s]
ACK_WAIT_S = 2.0


class BagReplay(Node):
    """Publishes the messages of a bag at their recorded pace."""

    def __init__(self) -> None:
        super().__init__('bag_replay')
        self.cfg = declare(self, PARAMS, DEFAULTS)
        path = self.cfg['bag']
        if not path:
            raise BagError("parameter 'bag' is required: -p bag:=PATH")
        try:
            self._reader = Reader(path)
            self._reader.open()
        except (ReaderError, OSError, FileNotFoundError) as err:
            raise BagError(f'cannot open bag {path}: {err}') from err
        self._pubs: dict[int, Any] = {}
        for conn in self._reader.connections:
            try:
                cls = message_class(conn.msgtype)
            except ValueError:
                self.get_logger().warning(f'skipping {conn.topic}: {conn.msgtype} is not '
                                          'installed here')
                continue
            qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
            self._pubs[conn.id] = self.create_publisher(cls, conn.topic, qos)
        self._clock_pub = self.create_publisher(Clock, '/clock', 10) if self.cfg['clock'] \
            else None
        self.finished = False
        self.published = 0
        self._wait_started = time.monotonic()
        self._iter = None
        self._pending = None
        self.timer = self.create_timer(0.001, self._step)

    def _ready(self) -> bool:
        want = self.cfg['wait_for_subscribers']
        if want <= 0 or not self._pubs:
            return True
        first = next(iter(self._pubs.values()))
        return (first.get_subscription_count() >= want
                or time.monotonic() - self._wait_started > 10.0)

    def _restart(self) -> None:
        conns = [c for c in self._reader.connections if c.id in self._pubs]
        self._iter = self._reader.messages(connections=conns)
        self._pending = None
        self._t0_bag = None
        self._t0_wall = time.monotonic()

    def _step(self) -> None:
        if self.finished:
            return
        if self._iter is None:
            if not self._ready():
                return
            self._restart()
        # publish everything that is due, then yield to the executor
        deadline = time.monotonic() + 0.02
        while time.monotonic() < deadline:
            if self._pending is None:
                try:
                    self._pending = next(self._iter)
                except StopIteration:
                    if self.cfg['loop']:
                        self._restart()
                        continue
                    self.get_logger().info(f'replayed {self.published} messages')
                    self._finish()
                    return
                except (ReaderError, ValueError) as err:
                    self.get_logger().error(f'the bag is damaged, replay stops: {err}')
                    self._finish()
                    return
            conn, stamp, data = self._pending
            if self._t0_bag is None:
                self._t0_bag = stamp
            due = self._t0_wall + (stamp - self._t0_bag) * 1e-9 / self.cfg['rate']
            wait = due - time.monotonic()
            if wait > 0.002:
                if wait < 0.01:
                    time.sleep(wait)
                else:
                    return  # not yet due: the timer comes back
            self._pending = None
            if self._clock_pub is not None:
                clock = Clock()
                clock.clock.sec, clock.clock.nanosec = divmod(stamp, 1_000_000_000)
                self._clock_pub.publish(clock)
            self._pubs[conn.id].publish(bytes(data))
            self.published += 1

    def _finish(self) -> None:
        """
        End the replay once the reliable subscribers have what was sent (ACK_WAIT_S at most).

        A node that exits at once can take with it the retransmissions of its last messages
        (once, on a loaded machine, a replay test got 17 of its 25 frames; which were
        missing was not recorded).
        """
        deadline = time.monotonic() + ACK_WAIT_S
        for pub in self._pubs.values():
            left = max(deadline - time.monotonic(), 0.0)
            pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
        self.finished = True

    def destroy_node(self) -> None:
        """Close the bag, then the node."""
        try:
            if hasattr(self, '_reader'):
                self._reader.close()
        except Exception:  # noqa: B902 - closing a damaged bag may fail; nothing is lost
            pass
        super().destroy_node()


def main(args=None) -> int:
    """Run the replay node until the bag ends (or forever with ``loop``)."""
    return spin_node(BagReplay, args, until=lambda node: node.finished, name='bag_replay')


if __name__ == '__main__':
    raise SystemExit(main())
