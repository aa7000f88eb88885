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

"""The pure-Python Brent root finder against known roots and scipy's."""

import math

from numpy.testing import assert_allclose
import pytest
from scipy.optimize import brentq as scipy_brentq
from spall_estimator.physics.roots import brentq


@pytest.mark.parametrize('f, a, b, root', [
    (lambda x: x * x - 2.0, 0.0, 2.0, math.sqrt(2.0)),
    (lambda x: math.cos(x) - x, 0.0, 1.0, 0.7390851332151607),
    (lambda x: x ** 3, -1.0, 0.5, 0.0),                   # a triple root
    (lambda x: math.exp(x) - 1e-6, -20.0, 0.0, math.log(1e-6)),
    (lambda x: 1e-9 * (x - 3e-5), 0.0, 1e-3, 3e-5),       # tiny scale, as for spall times
    (lambda x: x - 1.0 if x > 1.0 else -1.0, 0.0, 5.0, 1.0),  # a step: bisection only
])
def test_known_roots(f, a, b, root):
    x = brentq(f, a, b, xtol=1e-15, rtol=1e-15, maxiter=200)
    assert abs(x - root) <= 1e-15 + 2e-15 * abs(root) + 1e-12 * (root == 0.0)
    assert_allclose(x, scipy_brentq(f, a, b, xtol=1e-15, rtol=1e-15, maxiter=200),
                    rtol=1e-13, atol=1e-14)


def test_tolerance_is_honoured():
    x = brentq(lambda t: t - 0.123456789, 0.0, 1.0, xtol=1e-4, rtol=4.4e-16)
    assert abs(x - 0.123456789) <= 1e-4


def test_bad_brackets_are_refused():
    with pytest.raises(ValueError, match='different signs'):
        brentq(lambda x: x * x + 1.0, -1.0, 1.0)
    with pytest.raises(ValueError, match='not finite'):
        brentq(lambda x: math.nan, -1.0, 1.0)
