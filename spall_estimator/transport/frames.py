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
The acceleration frame format, used by bags, nodes and tests alike.

Acceleration travels as ``std_msgs/msg/Float64MultiArray``:

- ``layout.dim = [{label: 'channel', size: 1, stride: N},
  {label: 'sample', size: N, stride: N}]`` and ``layout.data_offset = 4``;
- ``data[0:4] = [stamp_sec, stamp_nanosec, sample_rate_hz, seq]``: the time of the
  first sample, the sample rate, and a frame counter that grows by one a frame;
- ``data[4:4+N]``: the N samples, vertical outer-ring acceleration in m/s^2,
  positive up.

This module encodes and decodes the layout and payload as plain values and
numpy arrays, so it serves rclpy messages, rosbags messages and any driver.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Sequence

import numpy as np
import numpy.typing as npt

from spall_estimator.errors import FrameError

DATA_OFFSET = 4
HEADER_FIELDS = ('stamp_sec', 'stamp_nanosec', 'sample_rate_hz', 'seq')
MSGTYPE = 'std_msgs/msg/Float64MultiArray'
_MAX_EXACT = 2 ** 53  # larger integers do not survive a double


@dataclass(frozen=True)
class AccelFrame:
    """
    One decoded frame.

    :param stamp_sec: seconds of the first sample's time [s].
    :param stamp_nanosec: nanoseconds of it, in [0, 1e9) [ns].
    :param sample_rate: [Hz].
    :param seq: frame counter.
    :param samples: vertical acceleration, positive up [m/s^2] (a view into the message
        data where the input allows).
    """

    stamp_sec: int
    stamp_nanosec: int
    sample_rate: float
    seq: int
    samples: npt.NDArray[np.float64]

    @property
    def t0(self) -> float:
        """Time of the first sample [s]."""
        return self.stamp_sec + self.stamp_nanosec * 1e-9

    @property
    def stamp_ns(self) -> int:
        """Time of the first sample [ns], exact."""
        return self.stamp_sec * 1_000_000_000 + self.stamp_nanosec

    @property
    def duration(self) -> float:
        """Length of the frame [s]."""
        return len(self.samples) / self.sample_rate


def split_stamp(t_ns: int) -> tuple[int, int]:
    """
    Split a time in nanoseconds into (sec, nanosec).

    :param t_ns: time [ns], not negative.
    :returns: ``(sec, nanosec)``.
    """
    if t_ns < 0:
        raise FrameError(f'stamp must not be negative, got {t_ns} ns')
    return int(t_ns // 1_000_000_000), int(t_ns % 1_000_000_000)


def layout_dims(n: int) -> list[dict[str, Any]]:
    """
    Build the ``layout.dim`` entries of a frame of ``n`` samples.

    :param n: number of samples.
    :returns: two dicts with ``label``, ``size`` and ``stride``.
    """
    return [{'label': 'channel', 'size': 1, 'stride': n},
            {'label': 'sample', 'size': n, 'stride': n}]


def encode_payload(samples: npt.ArrayLike, stamp_sec: int, stamp_nanosec: int,
                   sample_rate: float, seq: int) -> npt.NDArray[np.float64]:
    """
    Build the ``data`` array of a frame.

    :param samples: acceleration [m/s^2].
    :param stamp_sec: [s] of the first sample.
    :param stamp_nanosec: [ns] of the first sample, in [0, 1e9).
    :param sample_rate: [Hz].
    :param seq: frame counter, not negative.
    :returns: ``[stamp_sec, stamp_nanosec, sample_rate, seq, samples...]``.
    :raises FrameError: for a header field out of range or no samples.
    """
    x = np.asarray(samples, dtype=np.float64).ravel()
    if x.size == 0:
        raise FrameError('a frame needs at least one sample')
    _check_header(float(stamp_sec), float(stamp_nanosec), float(sample_rate), float(seq))
    out = np.empty(DATA_OFFSET + x.size)
    out[:DATA_OFFSET] = (stamp_sec, stamp_nanosec, sample_rate, seq)
    out[DATA_OFFSET:] = x
    return out


def _check_header(sec: float, nsec: float, rate: float, seq: float) -> None:
    for name, value in zip(HEADER_FIELDS, (sec, nsec, rate, seq)):
        if not math.isfinite(value):
            raise FrameError(f'header field {name} is not finite: {value!r}')
    if sec < 0 or sec != int(sec) or sec >= _MAX_EXACT:
        raise FrameError(f'stamp_sec must be a non-negative whole number, got {sec!r}')
    if not (0 <= nsec < 1e9) or nsec != int(nsec):
        raise FrameError(f'stamp_nanosec must be a whole number in [0, 1e9), got {nsec!r}')
    if rate <= 0:
        raise FrameError(f'sample_rate_hz must be positive, got {rate!r}')
    if seq < 0 or seq != int(seq) or seq >= _MAX_EXACT:
        raise FrameError(f'seq must be a non-negative whole number, got {seq!r}')


def decode(dims: Sequence[Any], data_offset: int, data: npt.ArrayLike) -> AccelFrame:
    """
    Decode and check one frame.

    :param dims: ``layout.dim``: objects or dicts with ``label``, ``size``, ``stride``.
    :param data_offset: ``layout.data_offset``.
    :param data: ``data`` (any float sequence; a numpy array is not copied).
    :returns: the frame; ``samples`` is a view into ``data`` when it is a float64 array.
    :raises FrameError: naming what is wrong: the layout, the offset, the length, a
        header field, or non-finite samples.
    """
    arr = np.asarray(data, dtype=np.float64)
    if arr.ndim != 1:
        raise FrameError(f'data must be one-dimensional, got shape {arr.shape}')
    if data_offset != DATA_OFFSET:
        raise FrameError(f'layout.data_offset must be {DATA_OFFSET}, got {data_offset}')
    if len(dims) != 2:
        raise FrameError(f"layout.dim must have 2 entries ('channel', 'sample'), "
                         f'got {len(dims)}')
    fields = [_dim(d) for d in dims]
    (l0, s0, st0), (l1, s1, st1) = fields
    if (l0, l1) != ('channel', 'sample'):
        raise FrameError(f"layout.dim labels must be ('channel', 'sample'), got ({l0!r}, "
                         f'{l1!r})')
    if s0 != 1:
        raise FrameError(f'one channel expected, layout says {s0}')
    if s1 != st1 or st0 != s1:
        raise FrameError(f'inconsistent strides: channel stride {st0}, sample size {s1}, '
                         f'sample stride {st1}')
    if s1 == 0:
        raise FrameError('empty frame: no samples')
    if arr.size != DATA_OFFSET + s1:
        raise FrameError(f'data holds {arr.size} values, the layout says '
                         f'{DATA_OFFSET} + {s1}')
    sec, nsec, rate, seq = (float(v) for v in arr[:DATA_OFFSET])
    _check_header(sec, nsec, rate, seq)
    samples = arr[DATA_OFFSET:]
    if not np.all(np.isfinite(samples)):
        bad = int(np.count_nonzero(~np.isfinite(samples)))
        raise FrameError(f'{bad} of {s1} samples are not finite')
    return AccelFrame(int(sec), int(nsec), rate, int(seq), samples)


def _dim(d: Any) -> tuple[str, int, int]:
    if isinstance(d, dict):
        return str(d.get('label')), int(d.get('size', -1)), int(d.get('stride', -1))
    return str(d.label), int(d.size), int(d.stride)
