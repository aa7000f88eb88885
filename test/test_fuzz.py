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

"""Fuzzing the frame decoder and the YAML loader: a clear error or a valid result, nothing else."""

import math

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
from spall_estimator.config import default_config_path, load_config
from spall_estimator.errors import ConfigError, FrameError
from spall_estimator.transport import frames as ff

TABLE1 = default_config_path().read_text()

dims = st.lists(st.fixed_dictionaries({
    'label': st.sampled_from(['channel', 'sample', 'x', '']),
    'size': st.integers(-3, 12), 'stride': st.integers(-3, 12)}), max_size=3)
values = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=400, deadline=None)
@given(dims=dims, offset=st.integers(-2, 8), data=st.lists(values, max_size=20))
def test_decoder_never_fails_unclearly(dims, offset, data):
    try:
        frame = ff.decode(dims, offset, np.array(data, dtype=float))
    except FrameError as err:
        assert str(err)
        return
    # whatever passes is a valid frame, consistent with its layout
    assert len(frame.samples) == dims[1]['size'] >= 1
    assert np.all(np.isfinite(frame.samples)) and frame.sample_rate > 0
    assert frame.stamp_sec >= 0 and 0 <= frame.stamp_nanosec < 1e9 and frame.seq >= 0


@settings(max_examples=200, deadline=None)
@given(samples=st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=50),
       sec=st.integers(0, 2 ** 40), nsec=st.integers(0, 999_999_999),
       rate=st.floats(1.0, 1e7), seq=st.integers(0, 2 ** 40))
def test_encode_decode_round_trip(samples, sec, nsec, rate, seq):
    data = ff.encode_payload(samples, sec, nsec, rate, seq)
    frame = ff.decode(ff.layout_dims(len(samples)), ff.DATA_OFFSET, data)
    assert (frame.stamp_sec, frame.stamp_nanosec, frame.seq) == (sec, nsec, seq)
    assert frame.sample_rate == rate
    assert np.array_equal(frame.samples, np.array(samples))


lines = TABLE1.splitlines()
replacement = st.sampled_from(['1', '1.0', '-1.0', '1e9', '.nan', 'x', '[]', '{}', '', 'true',
                               '0', '0.0', '1e-30', '9999999999999.0', "'1.0'"])


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(index=st.integers(0, len(lines) - 1), value=replacement, drop=st.booleans())
def test_yaml_loader_never_fails_unclearly(tmp_path, index, value, drop):
    mutated = list(lines)
    line = mutated[index]
    if drop:
        del mutated[index]
    elif ':' in line and not line.strip().startswith('#'):
        key, _, rest = line.partition(':')
        comment = rest[rest.index('#'):] if '#' in rest else ''
        mutated[index] = f'{key}: {value} {comment}'
    path = tmp_path / 'fuzz.yaml'
    path.write_text('\n'.join(mutated) + '\n')
    try:
        cfg = load_config(path)
    except ConfigError as err:
        assert str(err) and '\n' not in str(err)
        return
    assert math.isfinite(cfg.shaft_speed) and cfg.shaft_speed > 0
    assert cfg.bearing.n_balls >= 3


def test_a_known_bad_value_is_named(tmp_path):
    path = tmp_path / 'bad.yaml'
    path.write_text(TABLE1.replace('ball_mass: 0.0065', 'ball_mass: 1e9'))
    with pytest.raises(ConfigError, match='bearing.ball_mass'):
        load_config(path)
