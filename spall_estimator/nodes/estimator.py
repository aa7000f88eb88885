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
``estimator``: the spall estimator node (``spall_estimator``).

Subscribes ``accel`` (frames) and ``joint_states``; publishes ``spall/width``
(``std_msgs/Float64``, m, the windowed estimate, on every update, at most once per
``output.min_period`` of stream),
``spall/time_to_impact`` (``std_msgs/Float64``, s, the A-to-D time of every
passage) and ``/diagnostics`` (1 Hz): ``<node>: Input stream`` and ``<node>: Spall
estimate``, ``<node>`` the node's name with its namespace (``spall_estimator`` in the
root namespace, ``wheel_fl/spall_estimator`` for bearing ``wheel_fl``). Everything is
timed by the frames' own stamps, so live, replayed and faster-than-real-time streams
give the same answers.

    ros2 run spall_estimator estimator --ros-args --params-file config/table1.yaml
    ros2 run spall_estimator estimator --ros-args -p "bearings:=[wheel_fl, wheel_fr]"
        --params-file config/table1.yaml

The second serves two bearings in one process, one node each in its own namespace
(``/wheel_fl/accel``, ``/wheel_fl/spall/width``, ...), with one executor.
"""

from __future__ import annotations

from collections import deque
import math
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from spall_estimator.config import bearing_from_parameters
from spall_estimator.detection.detector import DetectorSettings
from spall_estimator.detection.ensemble import EnsembleSettings
from spall_estimator.detection.equaliser import EqualiserSettings
from spall_estimator.errors import FrameError
from spall_estimator.estimation.estimator import FLAG_BELOW_BOUND, FLAG_CHAIN, FLAG_FEW
from spall_estimator.estimation.estimator import FLAG_LOW_DETECTION
from spall_estimator.estimation.estimator import FLAG_NOISE, FLAG_UNRESOLVED, SpallEstimator
from spall_estimator.estimation.trend import growth_trend
from spall_estimator.nodes.common import check_update, declare_bearing_node
from spall_estimator.nodes.common import Placement, spin_node
from spall_estimator.parameters import ESTIMATOR_DEFAULTS, ESTIMATOR_PARAMS, OPERATING_PARAMS
from spall_estimator.transport.bags import decode_cdr_frame
from spall_estimator.transport.history import History, HistoryError, HistoryRow
from std_msgs.msg import Float64, Float64MultiArray

OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
STALE_AFTER_S = 2.0
#: frames are joined into blocks of this much stream before detection [s]: the core's cost
#: is partly per call (2.5% of a core in 1024-sample calls at 51.2 kHz, 1.4% in 4096; a
#: noisy bearing, its tracker running, 8.4-8.9% of a core in 0.08 s blocks, 6.8-6.9% in
#: 0.25 s, BENCHMARKS.md); passages and widths come out up to a block later
BLOCK_SECONDS = 0.25
#: wall time between two fits of the growth trend [s], and the most points it keeps [1]
TREND_EVERY_S = 5.0
TREND_POINTS = 200_000
SPEED_MAX_AGE_S = 1.0
#: frames join a block while their speed stays within this share of its first frame's;
#: the block is then processed at its frames' mean speed (for a steady drift within half
#: this share of each frame's own, within twice it at worst; a measured speed changes with
#: every joint state: joined only when equal, a shaft drifting by 3% gave blocks of one
#: joint state, 50 ms) [1]
SPEED_JOIN_SHARE = 2.5e-3
#: a block still pending after this long without frames is processed anyway [s]
IDLE_FLUSH_S = 0.5


#: flags under which spall/width is not published: the width rests on too few passages, or
#: on the few a noisy stream lets through (BENCHMARKS.md, issue 16: 25% off at an
#: impact-to-noise ratio of 3)
UNTRUSTED = frozenset((FLAG_FEW, FLAG_LOW_DETECTION))


class SpallEstimatorNode(Node):
    """
    Estimates the outer-race spall width from the acceleration frames.

    :param place: where the node lives in a process serving several bearings (its
        namespace, arguments and parameter files; ``hardware_id`` defaults to the
        bearing's name); ``None`` for the one node of the process, as started.
    """

    def __init__(self, place: Placement | None = None) -> None:
        place = place or Placement.as_started('spall_estimator')
        super().__init__(place.node_name, **place.node_kwargs())
        self.cfg = declare_bearing_node(self, ESTIMATOR_PARAMS, place.defaults(ESTIMATOR_DEFAULTS),
                                        place.params_files)
        #: status names "<node>: <task>", the node with its namespace, so that an
        #: aggregator can tell the bearings of a drivetrain apart
        self.diag_prefix = self.get_fully_qualified_name().lstrip('/')
        c = self.cfg
        if not c['health.warn_width'] < c['health.error_width']:
            raise ValueError('health.warn_width must be below health.error_width, got '
                             f"{c['health.warn_width']} and {c['health.error_width']}")
        self.bearing = bearing_from_parameters(c)
        self.core = SpallEstimator(
            self.bearing, c['sample_rate'], c['radial_load'], method=c['method'],
            window_passes=c['window.passes'], window_seconds=c['window.seconds'],
            settings=DetectorSettings(impact_sharpness=c['detector.impact_sharpness']),
            equaliser=EqualiserSettings(enabled=c['detector.equalise']),
            ensemble=EnsembleSettings(enabled=c['detector.ensemble']))
        self.add_on_set_parameters_callback(self._on_set)
        rel = (ReliabilityPolicy.RELIABLE if c['qos.reliability'] == 'reliable'
               else ReliabilityPolicy.BEST_EFFORT)
        # compile and tabulate before the first frame arrives, so a first burst does not pile
        # up behind it (the speed parameter is the best guess of the operating point)
        self.core.warm_up(c['shaft_speed'])
        # frames arrive serialized and are decoded as a bag's are (decode_cdr_frame): rclpy's
        # conversion to a message object cost a third of a point of a core (BENCHMARKS.md)
        self.create_subscription(Float64MultiArray, 'accel', self._on_frame,
                                 QoSProfile(depth=200, reliability=rel), raw=True)
        self.create_subscription(JointState, 'joint_states', self._on_joint, 10)
        self.width_pub = self.create_publisher(Float64, 'spall/width', 10)
        self.growth_pub = self.create_publisher(Float64, 'spall/growth_rate', 10)
        self.tti_pub = self.create_publisher(Float64, 'spall/time_to_impact', 50)
        self.diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        self.create_timer(1.0, self._publish_diagnostics)
        # stream bookkeeping
        self.frames = 0
        self._revision = -1
        self._published_t = -math.inf    # stream time of the last estimate [s]
        # frames wait until BLOCK_SECONDS of stream are pending: the core costs per call
        self._pending: list[np.ndarray] = []
        self._pending_n = 0
        self._pending_t0 = 0.0
        self._pending_speed: float | None = None
        self._pending_speed_sum = 0.0   # sum of the pending frames' speed x samples [Hz]
        self._pending_speed_varies = False
        self.dropped = 0
        self.bad = 0
        self.rate_mismatch = 0
        self.restarts = 0
        self.internal_errors = 0
        self.last_problem = ''
        self._last_seq: int | None = None
        self._next_t: float | None = None
        self._arrivals: deque[float] = deque(maxlen=500)
        self._last_arrival: float | None = None
        self._speed: tuple[float, float] | None = None  # (stamp s, Hz)
        #: frames received and not yet handled, each with the speed known on arrival
        self._inbox: list[tuple[bytes, tuple[float, float] | None]] = []
        self._inbox_values = 0
        self._joint_missing = False
        self._log_times: dict[str, float] = {}
        self._open_history()
        self.get_logger().info(
            f"estimating with {c['method']} for {c['hardware_id']}, speed from "
            f"{c['speed.source']}, load {c['radial_load']:g} N")

    # --------------------------------------------------------------- history
    def _open_history(self) -> None:
        """Open history.path and resume the trend from it (a problem is logged, not fatal)."""
        self.history: History | None = None
        self._points: deque[tuple[float, float, float]] = deque(maxlen=TREND_POINTS)
        self.trend = growth_trend([], [], self.cfg['health.error_width'])
        self._trend_at = -math.inf
        path = self.cfg['history.path']
        if not path:
            return
        try:
            self.history = History(path)
        except HistoryError as err:
            self.last_problem = str(err)
            self.get_logger().error(f'{err}: the estimates are not kept')
            return
        if self.history.set_aside:
            self.get_logger().warning(self.history.set_aside)
        last = self.history.last_stamp()
        if last is not None:
            rows = self.history.rows(since=last - self.cfg['trend.seconds'])
            self._points.extend((r.stamp_s, r.width_m, r.window_s) for r in rows)
            self._update_trend(force=True)
            self.get_logger().info(f'history {path}: resumed {len(rows)} estimates up to '
                                   f'stream time {last:.3f} s')

    def _keep(self, est, t: float) -> None:
        """Store one estimate update in the history and the trend's points."""
        window = self.core.passes
        span = window[-1].t_d - window[0].t_d if len(window) >= 2 else 0.0
        self._points.append((t, est.width, span))
        if self.history is not None:
            self.history.add(HistoryRow(
                t, est.width, est.ci[0], est.ci[1], est.tti_ad, est.n_passes,
                ' '.join(est.flags), self.core.shaft_hz, self.cfg['radial_load'], est.method,
                self.cfg['hardware_id'], est.basis, span))

    def _update_trend(self, force: bool = False) -> None:
        """Refit the growth every TREND_EVERY_S of wall time; publish the rate."""
        now = time.monotonic()
        if not force and now - self._trend_at < TREND_EVERY_S:
            return
        self._trend_at = now
        if self._points:
            newest = self._points[-1][0]
            pts = [p for p in self._points if p[0] >= newest - self.cfg['trend.seconds']]
            spans = [p[2] for p in pts if p[2] > 0]
            spacing = float(np.median(spans)) if spans else 0.0
            self.trend = growth_trend([p[0] for p in pts], [p[1] for p in pts],
                                      self.cfg['health.error_width'], min_spacing=spacing)
            if math.isfinite(self.trend.rate):
                self.growth_pub.publish(Float64(data=float(self.trend.rate)))

    def destroy_node(self) -> None:
        """Write the history's last rows, then destroy the node."""
        if getattr(self, 'history', None) is not None:
            try:
                self.history.close()
            except HistoryError as err:
                self.get_logger().error(str(err))
            self.history = None
        super().destroy_node()

    # ---------------------------------------------------------------- params
    def _on_set(self, params) -> SetParametersResult:
        problem = check_update(ESTIMATOR_PARAMS + OPERATING_PARAMS, params)
        if problem is not None:
            return SetParametersResult(successful=False, reason=problem)
        new = {p.name: p.value for p in params}
        warn = new.get('health.warn_width', self.cfg['health.warn_width'])
        err = new.get('health.error_width', self.cfg['health.error_width'])
        if not warn < err:
            return SetParametersResult(
                successful=False,
                reason=f'health.warn_width ({warn} m) must be below health.error_width '
                       f'({err} m)')
        self.cfg.update(new)
        if 'radial_load' in new:
            self.core.set_radial_load(float(new['radial_load']))
        if 'method' in new:
            self.core.set_method(new['method'])
        return SetParametersResult(successful=True)

    # ---------------------------------------------------------------- inputs
    def _say(self, key: str, text: str, error: bool = False) -> None:
        """Log once per key every 10 s at most: a bad stream must not flood the log."""
        now = time.monotonic()
        self.last_problem = text
        if now - self._log_times.get(key, -1e9) >= 10.0:
            self._log_times[key] = now
            # rclpy wants one severity per call site: two call sites
            if error:
                self.get_logger().error(text)
            else:
                self.get_logger().warning(text)

    def _on_joint(self, msg: JointState) -> None:
        name = self.cfg['speed.joint_name']
        if name not in msg.name:
            self._joint_missing = True
            self._say('joint', f"joint_states has no joint '{name}' (it has "
                      f"{', '.join(msg.name) or 'none'})")
            return
        k = list(msg.name).index(name)
        if k >= len(msg.velocity) or not math.isfinite(msg.velocity[k]):
            self._say('joint', f"joint_states gives no finite velocity for '{name}'")
            return
        self._joint_missing = False
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self._speed = (stamp, float(msg.velocity[k]) / (2.0 * math.pi))

    def _shaft_hz(self, t0: float, measured: tuple[float, float] | None) -> float | None:
        """Give the shaft speed of a frame starting at ``t0`` [s] [Hz], or None."""
        if self.cfg['speed.source'] == 'parameter':
            return float(self.cfg['shaft_speed'])
        if measured is None:
            return None
        stamp, hz = measured
        if abs(t0 - stamp) > SPEED_MAX_AGE_S:
            return None
        return hz

    def _on_frame(self, data: bytes) -> None:
        # a frame is only noted on arrival, with the shaft speed known then; the frames of
        # a block are decoded and checked together when the block is due, or at the next
        # diagnostics (the block waits for its last frame anyway; one by one, each woken
        # cold, decoding took 100 us a frame against 13 us in a row: BENCHMARKS.md)
        now = time.monotonic()
        self._arrivals.append(now)
        self._last_arrival = now
        self._inbox.append((data, self._speed))
        self._inbox_values += len(data) // 8
        # as soon as the block may be complete, counting its frames already pending (a
        # drain at the diagnostics): a frame's values are its samples and its header, at
        # most its serialized bytes over 8 (the layout's few bytes more: a drain early by a
        # frame at most, which leaves an incomplete block pending). A block cut short by a
        # change of speed is seen only at that drain: up to a block late (its passages and
        # widths the same)
        if self._pending_n + self._inbox_values >= BLOCK_SECONDS * self.cfg['sample_rate']:
            self._drain()

    def _drain(self) -> None:
        """Handle the frames noted since the last drain, in their order of arrival."""
        inbox, self._inbox = self._inbox, []
        self._inbox_values = 0
        for data, measured in inbox:
            try:
                self._handle_frame(data, measured)
            except Exception as err:  # noqa: B902 - a bad frame must never stop the node
                self.internal_errors += 1
                self._pending.clear()
                self._pending_n = 0
                self.core.reset_stream()
                self._say('internal', f'frame dropped after an unexpected error: '
                          f'{type(err).__name__}: {err}', True)

    def _handle_frame(self, data: bytes, measured: tuple[float, float] | None) -> None:
        """Check one serialized frame, add it to the pending block (``measured``: _speed)."""
        try:
            frame = decode_cdr_frame(data)
        except FrameError as err:
            self.bad += 1
            self._say('bad', f'dropped a malformed frame: {err}')
            return
        if abs(frame.sample_rate - self.cfg['sample_rate']) > 1e-6 * self.cfg['sample_rate']:
            self.rate_mismatch += 1
            expected = self.cfg['sample_rate']
            self._say('rate', f'dropped a frame at {frame.sample_rate:g} Hz: the estimator '
                      f'expects {expected:g} Hz (parameter sample_rate)', True)
            return
        if self._last_seq is not None:
            if frame.seq == self._last_seq + 1:
                if self._next_t is not None and frame.t0 < self._next_t - 0.5 / frame.sample_rate:
                    self._say('time', 'frame stamps went backwards: the stream restarts')
                    self._restart()
            elif frame.seq > self._last_seq + 1:
                self.dropped += frame.seq - self._last_seq - 1
                self._say('gap', f'{frame.seq - self._last_seq - 1} frames lost before seq '
                          f'{frame.seq}')
                self._restart()
            elif frame.seq == self._last_seq:
                self._say('repeat', f'frame seq {frame.seq} repeated: dropped')
                self.bad += 1
                return
            else:
                self.restarts += 1
                self._say('restart', f'seq went back from {self._last_seq} to {frame.seq}: '
                          'the source restarted')
                self._restart()
        self._last_seq = frame.seq
        self._next_t = frame.t0 + frame.duration
        self.frames += 1
        speed = self._shaft_hz(frame.t0, measured)
        if self._pending and not _joinable(speed, self._pending_speed):
            self._flush()
        if not self._pending:
            self._pending_t0, self._pending_speed = frame.t0, speed
            self._pending_speed_sum = 0.0
            self._pending_speed_varies = False
        self._pending.append(frame.samples)
        self._pending_n += frame.samples.size
        if speed is not None:
            self._pending_speed_sum += speed * frame.samples.size
            self._pending_speed_varies |= speed != self._pending_speed
        if self._pending_n >= BLOCK_SECONDS * frame.sample_rate:
            self._flush()

    def _restart(self) -> None:
        """Process what is pending, then start the stream anew (a gap, a restart)."""
        self._flush()
        self.core.reset_stream()

    def _flush(self) -> None:
        """Run the core on the pending frames (joined: per call it costs the same)."""
        if not self._pending:
            return
        x = self._pending[0] if len(self._pending) == 1 else np.concatenate(self._pending)
        t0, speed = self._pending_t0, self._pending_speed
        if speed is not None and self._pending_speed_varies:
            speed = self._pending_speed_sum / x.size
        self._pending.clear()
        self._pending_n = 0
        passes = self.core.process(x, t0, speed)
        for p in passes:
            self.tti_pub.publish(Float64(data=float(p.tti_ad)))
        t_end = t0 + x.size / self.cfg['sample_rate']
        due = t_end >= self._published_t + self.cfg['output.min_period'] or \
            t_end < self._published_t
        if self.core.revision != self._revision and due:
            # new passages, or a new timing of the ensemble (the estimate is evaluated at
            # most once per output.min_period of stream: it costs more than the detection)
            self._revision = self.core.revision
            self._published_t = t_end
            est = self.core.estimate()
            # a width from a handful of passages, or from the few a noisy stream lets
            # through, is not published (diagnostics still show it, flagged)
            if math.isfinite(est.width) and not UNTRUSTED.intersection(est.flags):
                self.width_pub.publish(Float64(data=float(est.width)))
                self._keep(est, t_end)

    # ----------------------------------------------------------- diagnostics
    def _publish_diagnostics(self) -> None:
        if self.history is not None:
            try:
                self.history.commit()
            except HistoryError as err:
                self._say('history', str(err), True)
        self._drain()   # the counters below count every frame received so far
        now = time.monotonic()
        if self._pending and self._last_arrival is not None and \
                now - self._last_arrival > IDLE_FLUSH_S:
            self._flush()  # the stream paused or ended: its last block is not held back
        self._update_trend()
        arr = DiagnosticArray()
        arr.header.stamp = self.get_clock().now().to_msg()
        arr.status = [self._stream_status(now), self._estimate_status()]
        self.diag_pub.publish(arr)

    def _kv(self, pairs) -> list[KeyValue]:
        return [KeyValue(key=k, value=v) for k, v in pairs]

    def _stream_status(self, now: float) -> DiagnosticStatus:
        recent = [t for t in self._arrivals if now - t <= 1.0]
        st = DiagnosticStatus(name=f'{self.diag_prefix}: Input stream',
                              hardware_id=self.cfg['hardware_id'])
        if self._last_arrival is None or now - self._last_arrival > STALE_AFTER_S:
            st.level, st.message = STALE, 'no frames'
        elif self.rate_mismatch and self.frames == 0:
            st.level, st.message = ERROR, 'sample rate mismatch'
        elif self.bad or self.dropped or self.rate_mismatch or self.restarts or \
                self.internal_errors:
            st.level, st.message = WARN, self.last_problem or 'stream problems'
        else:
            st.level, st.message = OK, 'receiving frames'
        st.values = self._kv([
            ('Frame rate (Hz)', f'{len(recent):d}'),
            ('Frames received', str(self.frames)),
            ('Dropped frames (seq gaps)', str(self.dropped)),
            ('Malformed frames', str(self.bad)),
            ('Sample rate mismatches', str(self.rate_mismatch)),
            ('Source restarts', str(self.restarts)),
            ('Internal errors', str(self.internal_errors)),
            ('Expected sample rate (Hz)', f"{self.cfg['sample_rate']:g}"),
            ('Last seq', '' if self._last_seq is None else str(self._last_seq)),
            ('Speed source', self.cfg['speed.source']),
        ])
        return st

    def _estimate_status(self) -> DiagnosticStatus:
        e = self.core.estimate()
        st = DiagnosticStatus(name=f'{self.diag_prefix}: Spall estimate',
                              hardware_id=self.cfg['hardware_id'])
        flags = list(e.flags)
        if self._joint_missing:
            flags.append('joint_missing')
        if not math.isfinite(e.width):
            st.level = WARN if any(f.startswith(('speed', 'load', 'joint')) for f in flags) \
                else OK
            st.message = 'no spall passages detected' if st.level == OK else \
                'cannot estimate: ' + ', '.join(f for f in flags if f != 'few_passes')
            if FLAG_NOISE in flags and st.level == OK:
                # impacts repeat at the ball-pass period but are too weak to time: a spall
                # may be there, this sensor cannot size it
                st.level = WARN
                st.message = ('impacts at the ball-pass frequency, too weak to time '
                              f'(impact-to-noise ratio {e.snr:.2g})')
        else:
            st.level = ERROR if e.width >= self.cfg['health.error_width'] else \
                WARN if e.width >= self.cfg['health.warn_width'] else OK
            # below the bound the width is an upper limit: the balls do not fly, or too
            # briefly to time, or the chain took the impact and the passages timed what
            # follows it (the re-loading behind a 25.6 kHz DAQ's anti-aliasing)
            why = ('flight not resolved through the chain' if FLAG_CHAIN in flags
                   else 'flights too short to time')
            st.message = (f'spall at most {e.width * 1e3:.2f} mm (at the lower bound)'
                          if FLAG_BELOW_BOUND in flags else
                          f'spall at most {e.width * 1e3:.2f} mm ({why})'
                          if FLAG_UNRESOLVED in flags else f'spall {e.width * 1e3:.2f} mm')

        def mm(x: float) -> str:
            return f'{x * 1e3:.4f}' if math.isfinite(x) else ''

        st.values = self._kv([
            ('Spall width (mm)', mm(e.width)),
            ('Interval low (mm)', mm(e.ci[0])),
            ('Interval high (mm)', mm(e.ci[1])),
            ('Time to impact (ms)', f'{e.tti_ad * 1e3:.4f}' if math.isfinite(e.tti_ad) else ''),
            ('Passages', str(e.n_passes)),
            ('Rejected passages', str(e.n_rejected)),
            ('Method', e.method),
            ('Flags', ' '.join(flags)),
            ('Radial load (N)', f"{self.cfg['radial_load']:g}"),
            ('Chain modes (Hz)', ' '.join(f'{m.frequency:.0f}' for m in e.chain_modes)),
            ('Chain ring left (Hz)', ' '.join(f'{m.frequency:.0f}' for m in e.chain_ringing)),
            ('Machine tones (Hz)', ' '.join(f'{f:.0f}' for f in e.chain_tones)),
            ('Impact sharpness', f'{e.sharpness:.2f}' if math.isfinite(e.sharpness) else ''),
            ('Flight ring (share of the impact)',
             f'{e.flight_ring:.2f}' if math.isfinite(e.flight_ring) else ''),
            ('Impact-to-noise ratio', f'{e.snr:.3g}' if math.isfinite(e.snr) else ''),
            ('Ball-pass line (dB)', f'{e.line_db:.1f}' if math.isfinite(e.line_db) else ''),
            ('Ball-pass line amplitude (m/s^2)',
             f'{e.line_amplitude:.4g}' if math.isfinite(e.line_amplitude) else ''),
            ('Estimate basis', e.basis),
            ('Growth rate (mm/h)', _per_hour(self.trend.rate)),
            ('Growth rate low (mm/h)', _per_hour(self.trend.ci[0])),
            ('Growth rate high (mm/h)', _per_hour(self.trend.ci[1])),
            ('Time to error width (h)', '' if self.trend.time_to_error is None
             else f'{self.trend.time_to_error / 3600.0:.4g}'),
        ])
        return st


def _joinable(speed: float | None, first: float | None) -> bool:
    """Tell whether a frame of ``speed`` may join a block begun at ``first`` [Hz]."""
    if speed is None or first is None:
        return speed is None and first is None
    return abs(speed - first) <= SPEED_JOIN_SHARE * abs(first)


def _per_hour(rate: float) -> str:
    """Write a growth rate [m/s] as mm/h, empty when unknown."""
    return f'{rate * 1e3 * 3600.0:.4g}' if math.isfinite(rate) else ''


def main(args=None) -> int:
    """Run the estimator node (or one per name of ``bearings``) until shutdown."""
    return spin_node(SpallEstimatorNode, args, name='spall_estimator', bearings=True)


if __name__ == '__main__':
    raise SystemExit(main())
