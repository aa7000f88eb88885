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
rosbag2 files of acceleration frames and shaft speed, through rosbags (no ROS needed).

Bags are rosbag2 metadata version 9, MCAP storage by default (as Jazzy records)
or sqlite3. ``/accel`` holds frames in the project's frame format
(:mod:`spall_estimator.transport.frames`), ``/joint_states`` the shaft's speed
(joint ``shaft``, rad/s). The simulated truth goes into the metadata's
``custom_data`` under ``spall_estimator.truth`` as JSON.

Reading is forgiving where a user's data is concerned: a bag whose file was cut
off or damaged part-way is read up to the damage (by a sequential scan of the
MCAP records or the sqlite rows), and :attr:`BagReader.damage` says where and why.
"""

from __future__ import annotations

from dataclasses import dataclass
from io import BytesIO
import json
import math
from pathlib import Path
import sqlite3
import struct
import tempfile
from typing import Any, Iterator, Union

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability
from rosbags.interfaces import QosTime
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.errors import ReaderError, WriterError
from rosbags.typesys import get_typestore, Stores

from spall_estimator.errors import BagError, FrameError
from spall_estimator.transport import frames as ff

ACCEL_TOPIC = '/accel'
SPEED_TOPIC = '/joint_states'
JOINT_NAME = 'shaft'
JOINT_MSGTYPE = 'sensor_msgs/msg/JointState'
TRUTH_KEY = 'spall_estimator.truth'
#: custom-data key of an imported recording's origin (file, channel, scale, units), JSON
SOURCE_KEY = 'spall_estimator.source'
STORAGES = ('mcap', 'sqlite3')

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
_F64MA = TYPESTORE.types[ff.MSGTYPE]
_LAYOUT = TYPESTORE.types['std_msgs/msg/MultiArrayLayout']
_DIM = TYPESTORE.types['std_msgs/msg/MultiArrayDimension']
_JOINT = TYPESTORE.types[JOINT_MSGTYPE]
_HEADER = TYPESTORE.types['std_msgs/msg/Header']
_TIME = TYPESTORE.types['builtin_interfaces/msg/Time']

_ZERO = QosTime(0, 0)
_INFINITE = QosTime(9223372036, 854775807)
#: what the simulator node offers on /accel: reliable, keep last 50
ACCEL_QOS = Qos(QosHistory.KEEP_LAST, 50, QosReliability.RELIABLE, QosDurability.VOLATILE,
                _INFINITE, _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False)
SPEED_QOS = Qos(QosHistory.KEEP_LAST, 10, QosReliability.RELIABLE, QosDurability.VOLATILE,
                _INFINITE, _INFINITE, QosLiveliness.AUTOMATIC, _INFINITE, False)


@dataclass(frozen=True)
class SpeedSample:
    """
    Shaft speed from ``/joint_states``.

    :param stamp_ns: header stamp [ns].
    :param shaft_hz: shaft speed [Hz] (velocity / 2π).
    """

    stamp_ns: int
    shaft_hz: float

    @property
    def t(self) -> float:
        """Stamp [s]."""
        return self.stamp_ns * 1e-9


@dataclass(frozen=True)
class BadFrame:
    """
    A message on the acceleration topic that is not a valid frame.

    :param index: position among the topic's messages.
    :param stamp_ns: the bag's timestamp of the message [ns].
    :param reason: what is wrong with it.
    """

    index: int
    stamp_ns: int
    reason: str


BagItem = Union[ff.AccelFrame, SpeedSample, BadFrame]


def decode_cdr_frame(data: bytes | memoryview, msgtype: str = ff.MSGTYPE) -> ff.AccelFrame:
    """
    Decode and check one frame from its serialized message, as a bag or a live topic holds it.

    The estimator node takes its frames serialized (a raw subscription) and decodes them
    here, as the bags' frames are: rclpy's own conversion of a message cost it more.

    :param data: the message's CDR bytes, with their encapsulation header.
    :param msgtype: its type (the frame format's, ``std_msgs/msg/Float64MultiArray``).
    :returns: the frame; its samples a view into the decoded array.
    :raises FrameError: where the bytes are not such a message, or it breaks the format.
    """
    try:
        msg = TYPESTORE.deserialize_cdr(data, msgtype)
    except Exception as err:  # noqa: B902 - undecodable bytes are a bad frame
        raise FrameError(f'cannot deserialize: {err}') from err
    return ff.decode(msg.layout.dim, msg.layout.data_offset, msg.data)


def frame_message(frame: ff.AccelFrame) -> Any:
    """
    Build the rosbags ``Float64MultiArray`` of a frame.

    :param frame: the frame.
    :returns: a message for :data:`TYPESTORE`.
    """
    n = len(frame.samples)
    data = ff.encode_payload(frame.samples, frame.stamp_sec, frame.stamp_nanosec,
                             frame.sample_rate, frame.seq)
    dims = [_DIM(d['label'], d['size'], d['stride']) for d in ff.layout_dims(n)]
    return _F64MA(_LAYOUT(dims, ff.DATA_OFFSET), data)


def joint_message(stamp_ns: int, shaft_hz: float, angle: float) -> Any:
    """
    Build the rosbags ``JointState`` of the shaft.

    :param stamp_ns: stamp [ns].
    :param shaft_hz: speed [Hz]; written as velocity in rad/s.
    :param angle: shaft angle [rad].
    :returns: a message for :data:`TYPESTORE`.
    """
    sec, nsec = ff.split_stamp(stamp_ns)
    return _JOINT(_HEADER(_TIME(sec, nsec), ''), [JOINT_NAME], np.array([angle]),
                  np.array([2.0 * math.pi * shaft_hz]), np.zeros(0))


class BagWriter:
    """
    Write ``/accel`` frames and ``/joint_states`` into a new rosbag2 bag.

    :param path: the bag directory to create; it must not exist.
    :param storage: ``mcap`` (default) or ``sqlite3``.
    :param truth: simulated truth to record in the metadata.
    :param source: origin of imported samples to record in the metadata.
    :raises BagError: if the path exists or cannot be written.
    """

    def __init__(self, path: str | Path, storage: str = 'mcap',
                 truth: dict[str, Any] | None = None,
                 source: dict[str, Any] | None = None) -> None:
        if storage not in STORAGES:
            raise BagError(f"unknown storage {storage!r}: use one of {', '.join(STORAGES)}")
        self.path = Path(path)
        plugin = StoragePlugin.MCAP if storage == 'mcap' else StoragePlugin.SQLITE3
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=plugin)
            if truth is not None:
                self._writer.set_custom_data(TRUTH_KEY, json.dumps(truth, sort_keys=True))
            if source is not None:
                self._writer.set_custom_data(SOURCE_KEY, json.dumps(source, sort_keys=True))
            self._writer.open()
        except (WriterError, OSError) as err:
            raise BagError(f'cannot create bag {self.path}: {err}') from err
        self._accel = self._writer.add_connection(
            ACCEL_TOPIC, ff.MSGTYPE, typestore=TYPESTORE, offered_qos_profiles=[ACCEL_QOS])
        self._speed = self._writer.add_connection(
            SPEED_TOPIC, JOINT_MSGTYPE, typestore=TYPESTORE, offered_qos_profiles=[SPEED_QOS])
        self.frames_written = 0
        self.speeds_written = 0

    def write_frame(self, frame: ff.AccelFrame) -> None:
        """
        Append one frame, timestamped with its own stamp.

        :param frame: the frame.
        """
        raw = TYPESTORE.serialize_cdr(frame_message(frame), ff.MSGTYPE)
        self._writer.write(self._accel, frame.stamp_ns, raw)
        self.frames_written += 1

    def write_speed(self, stamp_ns: int, shaft_hz: float, angle: float = 0.0) -> None:
        """
        Append one shaft speed sample.

        :param stamp_ns: stamp [ns].
        :param shaft_hz: shaft speed [Hz].
        :param angle: shaft angle [rad].
        """
        raw = TYPESTORE.serialize_cdr(joint_message(stamp_ns, shaft_hz, angle), JOINT_MSGTYPE)
        self._writer.write(self._speed, stamp_ns, raw)
        self.speeds_written += 1

    def close(self) -> None:
        """Finish the bag (index, summary, metadata.yaml)."""
        self._writer.close()

    def __enter__(self) -> BagWriter:
        """Use as a context manager."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the bag, also after an error, so what was written stays readable."""
        self.close()


class _Damage(Exception):
    """Raised by the recovery scanners where the file stops making sense."""


class BagReader:
    """
    Read frames and speed samples from a bag in time order.

    :param path: the bag directory (or its single storage file).
    :param topic: acceleration topic.
    :param speed_topic: joint state topic.
    :param joint: the joint whose velocity is the shaft speed.
    :raises BagError: for a missing path, a bag that cannot be opened even
        sequentially, a bag without the acceleration topic, or one whose topic has
        the wrong type.
    """

    def __init__(self, path: str | Path, topic: str = ACCEL_TOPIC,
                 speed_topic: str = SPEED_TOPIC, joint: str = JOINT_NAME) -> None:
        self.path = Path(path)
        self.topic = topic
        self.speed_topic = speed_topic
        self.joint = joint
        #: why reading stopped early, or None
        self.damage: str | None = None
        self.truth: dict[str, Any] | None = None
        #: origin of an imported recording (:data:`SOURCE_KEY`), or None
        self.source: dict[str, Any] | None = None
        self.topics: dict[str, str] = {}
        self.storage = ''
        if not self.path.exists():
            raise BagError(f'no bag at {self.path}')
        self._storage_file = self._find_storage()
        self._indexed = True
        try:
            with Reader(self.path) as reader:
                self.topics = {c.topic: c.msgtype for c in reader.connections}
            self.truth = self._truth_from(self._custom_data())
            self.source = self._truth_from(self._custom_data(), SOURCE_KEY)
        except (ReaderError, OSError, ValueError, KeyError) as err:
            # the index or the metadata is unreadable: fall back to a sequential scan
            self._indexed = False
            self._open_reason = str(err) or type(err).__name__
            self.truth = self._truth_from(self._custom_data())
            self.topics = self._scan_topics()
        if topic not in self.topics:
            known = ', '.join(sorted(self.topics)) or 'none'
            raise BagError(f'bag {self.path} has no {topic} topic (topics: {known})')
        if self.topics[topic] != ff.MSGTYPE:
            raise BagError(f'{topic} in {self.path} holds {self.topics[topic]}, '
                           f'expected {ff.MSGTYPE}')

    # ------------------------------------------------------------------ files
    def _find_storage(self) -> Path | None:
        if self.path.is_file():
            return self.path
        for suffix in ('.mcap', '.db3'):
            files = sorted(self.path.glob(f'*{suffix}'))
            if files:
                self.storage = 'mcap' if suffix == '.mcap' else 'sqlite3'
                return files[0]
        return None

    def _custom_data(self) -> dict[str, str] | None:
        meta = self.path / 'metadata.yaml' if self.path.is_dir() else None
        if meta is None or not meta.is_file():
            return None
        try:
            import yaml
            doc = yaml.safe_load(meta.read_text(encoding='utf-8'))
            return doc['rosbag2_bagfile_information'].get('custom_data')
        except Exception:  # noqa: B902 - a damaged metadata file only loses the truth
            return None

    @staticmethod
    def _truth_from(custom: dict[str, str] | None, key: str = TRUTH_KEY
                    ) -> dict[str, Any] | None:
        if not custom or key not in custom:
            return None
        try:
            return json.loads(custom[key])
        except ValueError:
            return None

    # --------------------------------------------------------------- messages
    def _raw(self) -> Iterator[tuple[str, str, int, bytes]]:
        """Yield (topic, msgtype, timestamp, data), recording damage instead of raising."""
        wanted = {self.topic, self.speed_topic}
        if self._indexed:
            try:
                with Reader(self.path) as reader:
                    conns = [c for c in reader.connections if c.topic in wanted]
                    for conn, stamp, data in reader.messages(connections=conns):
                        yield conn.topic, conn.msgtype, stamp, data
                return
            except (ReaderError, OSError, ValueError, struct.error) as err:
                self.damage = f'the bag is damaged: {err}'
                return
        try:
            for item in self._scan():
                if item[0] in wanted:
                    yield item
        except _Damage as err:
            self.damage = f'{err} (the file could not be opened normally: {self._open_reason})'

    def _scan(self) -> Iterator[tuple[str, str, int, bytes]]:
        if self._storage_file is None:
            raise BagError(f'bag {self.path} has no .mcap or .db3 file')
        if self._storage_file.suffix == '.db3':
            return _scan_sqlite(self._storage_file)
        return _scan_mcap(self._storage_file)

    def _scan_topics(self) -> dict[str, str]:
        if self._storage_file is None:
            raise BagError(f'{self.path} is not a bag: no metadata, .mcap or .db3 file')
        try:
            if self._storage_file.suffix == '.db3':
                return _sqlite_topics(self._storage_file)
            return _mcap_topics(self._storage_file)
        except _Damage as err:
            raise BagError(f'cannot read bag {self.path}: {err}') from err

    def items(self) -> Iterator[BagItem]:
        """
        Yield frames, speed samples and bad frames in time order.

        :returns: a generator; after it ends, :attr:`damage` says whether the bag was
            read to its end.
        """
        index = 0
        for topic, msgtype, stamp, data in self._raw():
            if topic == self.topic:
                try:
                    yield decode_cdr_frame(data, msgtype)
                except FrameError as err:
                    yield BadFrame(index, stamp, str(err))
                index += 1
            elif topic == self.speed_topic and msgtype == JOINT_MSGTYPE:
                try:
                    msg = TYPESTORE.deserialize_cdr(data, msgtype)
                except Exception:  # noqa: B902 - a broken speed sample is skipped
                    continue
                if self.joint in msg.name:
                    k = msg.name.index(self.joint)
                    if k < len(msg.velocity) and math.isfinite(msg.velocity[k]):
                        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + \
                            msg.header.stamp.nanosec
                        yield SpeedSample(stamp_ns, float(msg.velocity[k]) / (2.0 * math.pi))


# ---------------------------------------------------------------- recovery scans
_MAGIC = b'\x89MCAP0\r\n'


def _mcap_records(path: Path) -> Iterator[tuple[int, bytes]]:
    """Yield (opcode, body) of the top-level MCAP records; _Damage where they stop."""
    try:
        blob = path.read_bytes()
    except OSError as err:
        raise _Damage(f'cannot read {path.name}: {err.strerror}') from err
    if not blob.startswith(_MAGIC):
        raise _Damage(f'{path.name} does not start with the MCAP magic')
    pos = len(_MAGIC)
    while pos < len(blob):
        if pos + 9 > len(blob):
            raise _Damage(f'{path.name} ends inside a record header at byte {pos}')
        op = blob[pos]
        (size,) = struct.unpack_from('<Q', blob, pos + 1)
        body_start = pos + 9
        if body_start + size > len(blob):
            if op == 0x06:
                # an uncompressed chunk cut short still holds whole messages: read them
                yield op, blob[body_start:]
            raise _Damage(f'{path.name} is cut off at byte {len(blob)}, inside a record '
                          f'that starts at byte {pos}')
        if op == 0x02 and blob[body_start + size:] == _MAGIC:  # footer, then end magic
            return
        yield op, blob[body_start:body_start + size]
        pos = body_start + size
    raise _Damage(f'{path.name} has no MCAP footer: the file was not closed')


def _string(buf: BytesIO) -> str:
    (n,) = struct.unpack('<I', buf.read(4))
    return buf.read(n).decode('utf-8')


def _mcap_walk(path: Path) -> Iterator[tuple[str, Any]]:
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}

    def handle(op: int, body: bytes) -> Iterator[tuple[str, Any]]:
        buf = BytesIO(body)
        if op == 0x03:  # schema: id, name, encoding, data
            (sid,) = struct.unpack('<H', buf.read(2))
            schemas[sid] = _string(buf)
        elif op == 0x04:  # channel: id, schema id, topic, encoding, metadata
            cid, sid = struct.unpack('<HH', buf.read(4))
            topic = _string(buf)
            channels[cid] = (topic, schemas.get(sid, ''))
            yield 'channel', channels[cid]
        elif op == 0x05:  # message: channel, sequence, log time, publish time, data
            cid, _, log_time, _ = struct.unpack('<HIQQ', buf.read(22))
            if cid in channels:
                topic, msgtype = channels[cid]
                yield 'message', (topic, msgtype, log_time, body[22:])
        elif op == 0x06:  # chunk: start, end, size, crc, compression, records
            _, _, usize, crc = struct.unpack('<QQQI', buf.read(28))
            compression = _string(buf)
            (csize,) = struct.unpack('<Q', buf.read(8))
            payload = buf.read(csize)
            if compression:
                from rosbags.rosbag2.storage_mcap import decompress
                payload = decompress(payload, compression, usize, crc)
            inner = 0
            while inner + 9 <= len(payload):
                iop = payload[inner]
                (isize,) = struct.unpack_from('<Q', payload, inner + 1)
                if inner + 9 + isize > len(payload):
                    break  # a message cut in two by the damage
                yield from handle(iop, payload[inner + 9:inner + 9 + isize])
                inner += 9 + isize

    for op, body in _mcap_records(path):
        try:
            yield from handle(op, body)
        except (struct.error, UnicodeDecodeError, ReaderError) as err:
            raise _Damage(f'{path.name} has a malformed record: {err}') from err


def _mcap_topics(path: Path) -> dict[str, str]:
    topics: dict[str, str] = {}
    try:
        for kind, value in _mcap_walk(path):
            if kind == 'channel':
                topics[value[0]] = value[1]
    except _Damage:
        if not topics:
            raise
    return topics


def _scan_mcap(path: Path) -> Iterator[tuple[str, str, int, bytes]]:
    for kind, value in _mcap_walk(path):
        if kind == 'message':
            yield value


def _sqlite_open(path: Path, workdir: Path) -> sqlite3.Connection:
    """
    Open a bag's sqlite3 file read-only; a file cut short is padded to its size first.

    SQLite refuses a truncated file outright; padded back to the page count its
    header records (in a copy), its intact pages read normally until the first lost one.
    """
    db = sqlite3.connect(f'file:{path}?mode=ro', uri=True)
    try:
        db.execute('SELECT count(*) FROM topics').fetchone()
        return db
    except sqlite3.DatabaseError:
        db.close()
    head = path.read_bytes()
    if len(head) < 100 or not head.startswith(b'SQLite format 3\0'):
        raise _Damage(f'{path.name} is not a sqlite3 file')
    (page,) = struct.unpack('>H', head[16:18])
    page = 65536 if page == 1 else page
    (pages,) = struct.unpack('>I', head[28:32])
    copy = workdir / path.name
    copy.write_bytes(head + b'\0' * max(0, pages * page - len(head)))
    return sqlite3.connect(f'file:{copy}?mode=ro', uri=True)


def _sqlite_topics(path: Path) -> dict[str, str]:
    with tempfile.TemporaryDirectory() as tmp:
        try:
            db = _sqlite_open(path, Path(tmp))
            try:
                return dict(db.execute('SELECT name, type FROM topics'))
            finally:
                db.close()
        except sqlite3.DatabaseError as err:
            raise _Damage(f'{path.name} is not a readable sqlite3 bag: {err}') from err


def _scan_sqlite(path: Path) -> Iterator[tuple[str, str, int, bytes]]:
    with tempfile.TemporaryDirectory() as tmp:
        try:
            db = _sqlite_open(path, Path(tmp))
        except sqlite3.DatabaseError as err:
            raise _Damage(f'{path.name} is not a readable sqlite3 bag: {err}') from err
        try:
            topics = {tid: (name, kind) for tid, name, kind in
                      db.execute('SELECT id, name, type FROM topics')}
            rows = db.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id')
            for tid, stamp, data in rows:
                if tid in topics:
                    yield topics[tid][0], topics[tid][1], int(stamp), bytes(data)
        except sqlite3.DatabaseError as err:
            raise _Damage(f'{path.name} is damaged: {err}') from err
        finally:
            db.close()
