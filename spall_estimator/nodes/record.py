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
``record``: write chosen live topics into a rosbag2 bag with rosbags.

For installs without ``ros2 bag record``. Each message is stored as received
(serialized CDR) with its receive time; the topic types come from the graph.

    ros2 run spall_estimator record --ros-args -p bag:=PATH [-p topics:="['/accel']"]
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.errors import WriterError
from spall_estimator.errors import BagError
from spall_estimator.nodes.common import declare, message_class, spin_node
from spall_estimator.parameters import ParamSpec
from spall_estimator.transport.bags import ACCEL_QOS, TYPESTORE

PARAMS = (
    ParamSpec('bag', str, 'Path of the bag directory to create [path].', read_only=True),
    ParamSpec('topics', list, 'Topics to record [names].', read_only=True),
    ParamSpec('storage', str, 'rosbag2 storage plugin.', choices=('mcap', 'sqlite3'),
              read_only=True),
    ParamSpec('duration', float, 'Stop after this long, 0 for until shutdown [s].',
              minimum=0.0, maximum=1e7, read_only=True),
)
DEFAULTS = {'bag': '', 'topics': ['/accel', '/joint_states'], 'storage': 'mcap',
            'duration': 0.0}


class BagRecorder(Node):
    """Subscribes to topics as they appear and writes what arrives."""

    def __init__(self) -> None:
        super().__init__('bag_recorder')
        self.cfg = declare(self, PARAMS, DEFAULTS)
        if not self.cfg['bag']:
            raise BagError("parameter 'bag' is required: -p bag:=PATH")
        plugin = StoragePlugin.MCAP if self.cfg['storage'] == 'mcap' else \
            StoragePlugin.SQLITE3
        try:
            self._writer = Writer(self.cfg['bag'], version=9, storage_plugin=plugin)
            self._writer.open()
        except (WriterError, OSError) as err:
            raise BagError(f"cannot create bag {self.cfg['bag']}: {err}") from err
        self._conns: dict[str, Any] = {}
        self._subs: dict[str, Any] = {}
        self.received = 0
        self._start = time.monotonic()
        self.finished = False
        self.create_timer(0.2, self._discover)
        self._discover()

    def _discover(self) -> None:
        if self.cfg['duration'] > 0 and time.monotonic() - self._start >= self.cfg['duration']:
            self.finished = True
            return
        known = dict(self.get_topic_names_and_types())
        for topic in self.cfg['topics']:
            if topic in self._subs or topic not in known or not known[topic]:
                continue
            type_name = known[topic][0]
            try:
                cls = message_class(type_name)
                conn = self._writer.add_connection(
                    topic, type_name, typestore=TYPESTORE,
                    offered_qos_profiles=[ACCEL_QOS])
            except (ValueError, KeyError, WriterError) as err:
                self.get_logger().warning(f'cannot record {topic} ({type_name}): {err}')
                self._subs[topic] = None
                continue
            self._conns[topic] = conn
            qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
            self._subs[topic] = self.create_subscription(
                cls, topic, lambda raw, t=topic: self._store(t, raw), qos, raw=True)
            self.get_logger().info(f'recording {topic} ({type_name})')

    def _store(self, topic: str, raw: bytes) -> None:
        stamp = self.get_clock().now().nanoseconds
        self._writer.write(self._conns[topic], stamp, raw)
        self.received += 1

    def destroy_node(self) -> None:
        """Close the bag so it is complete, then the node."""
        if hasattr(self, '_writer'):
            try:
                self._writer.close()
                self.get_logger().info(f"wrote {self.received} messages to {self.cfg['bag']}")
            except Exception as err:  # noqa: B902 - report, never lose the shutdown
                self.get_logger().error(f'closing the bag failed: {err}')
        super().destroy_node()


def main(args=None) -> int:
    """Record until shutdown or the configured duration."""
    return spin_node(BagRecorder, args, until=lambda node: node.finished, name='bag_recorder')


if __name__ == '__main__':
    raise SystemExit(main())
