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

"""The acceleration frame format: round trips, no copies, and a clear reason for bad frames."""

import math

import numpy as np
from numpy.testing import assert_array_equal
import pytest
from spall_estimator.errors import FrameError
from spall_estimator.transport import frames as ff


def encoded(n=5, sec=12, nsec=345, rate=51200.0, seq=7):
    samples = np.linspace(-1.0, 1.0, n)
    return samples, ff.layout_dims(n), ff.encode_payload(samples, sec, nsec, rate, seq)


def test_round_trip_and_layout():
    samples, dims, data = encoded()
    assert dims == [{'label': 'channel', 'size': 1, 'stride': 5},
                    {'label': 'sample', 'size': 5, 'stride': 5}]
    assert_array_equal(data[:4], [12, 345, 51200.0, 7])
    frame = ff.decode(dims, ff.DATA_OFFSET, data)
    assert (frame.stamp_sec, frame.stamp_nanosec, frame.sample_rate, frame.seq) == \
        (12, 345, 51200.0, 7)
    assert_array_equal(frame.samples, samples)
    assert frame.stamp_ns == 12_000_000_345
    assert math.isclose(frame.t0, 12.000000345, rel_tol=1e-15)
    assert math.isclose(frame.duration, 5 / 51200.0)
    # the samples are a view into the message data, not a copy
    assert np.shares_memory(frame.samples, data)


def test_split_stamp_is_exact():
    assert ff.split_stamp(1_797_195_325_202_317_231) == (1_797_195_325, 202_317_231)
    with pytest.raises(FrameError):
        ff.split_stamp(-1)


@pytest.mark.parametrize('mutate, reason', [
    (lambda d, o, x: (d[:1], o, x), 'must have 2 entries'),
    (lambda d, o, x: ([dict(d[0], label='x'), d[1]], o, x), 'labels must be'),
    (lambda d, o, x: ([dict(d[0], size=2), d[1]], o, x), 'one channel expected'),
    (lambda d, o, x: ([d[0], dict(d[1], stride=3)], o, x), 'inconsistent strides'),
    (lambda d, o, x: (d, 3, x), 'data_offset must be 4'),
    (lambda d, o, x: (d, o, x[:-1]), 'data holds 8 values'),
    (lambda d, o, x: (d, o, np.r_[np.nan, x[1:]]), 'stamp_sec is not finite'),
    (lambda d, o, x: (d, o, np.r_[-1.0, x[1:]]), 'stamp_sec must be a non-negative'),
    (lambda d, o, x: (d, o, np.r_[x[0], 1e9, x[2:]]), r'stamp_nanosec must be .* \[0, 1e9\)'),
    (lambda d, o, x: (d, o, np.r_[x[:2], 0.0, x[3:]]), 'sample_rate_hz must be positive'),
    (lambda d, o, x: (d, o, np.r_[x[:3], 1.5, x[4:]]), 'seq must be a non-negative whole'),
    (lambda d, o, x: (d, o, np.r_[x[:5], np.inf, x[6:]]), '1 of 5 samples are not finite'),
    (lambda d, o, x: (ff.layout_dims(0), o, x[:4]), 'empty frame'),
])
def test_malformed_frames_are_rejected_with_a_reason(mutate, reason):
    _, dims, data = encoded()
    with pytest.raises(FrameError, match=reason):
        ff.decode(*mutate(dims, ff.DATA_OFFSET, data))


def test_encode_refuses_nonsense():
    with pytest.raises(FrameError, match='at least one sample'):
        ff.encode_payload([], 0, 0, 51200.0, 0)
    with pytest.raises(FrameError, match='sample_rate_hz'):
        ff.encode_payload([1.0], 0, 0, -1.0, 0)
