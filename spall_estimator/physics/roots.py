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
A bracketing scalar root finder (Brent 1973), so the closed forms need no scipy.optimize.

Importing ``scipy.optimize`` takes most of a second; the closed forms, the
``theory`` and ``bearing`` commands and the YAML loader need only one robust
bracketing root finder, which this module gives in pure Python.
"""

from __future__ import annotations

import math
from typing import Callable

_EPS = 2.220446049250313e-16


def brentq(f: Callable[[float], float], a: float, b: float, xtol: float = 2e-12,
           rtol: float = 4 * _EPS, maxiter: int = 100) -> float:
    """
    Find a root of ``f`` in ``[a, b]`` by Brent's method.

    Inverse quadratic interpolation or the secant step where they make progress,
    bisection where they do not; the bracket always holds a sign change.

    :param f: a continuous function of one float.
    :param a: one end of the bracket.
    :param b: the other end; ``f(a)`` and ``f(b)`` must differ in sign (or one be 0).
    :param xtol: absolute tolerance on the root (same unit as ``a``).
    :param rtol: relative tolerance on the root [1].
    :param maxiter: most iterations.
    :returns: the root, within ``xtol + rtol |root|``.
    :raises ValueError: if ``f(a)`` and ``f(b)`` have the same sign, or no convergence.
    """
    fa, fb = float(f(a)), float(f(b))
    if not (math.isfinite(fa) and math.isfinite(fb)):
        raise ValueError(f'f is not finite at the ends of the bracket [{a!r}, {b!r}]')
    if fa == 0.0:
        return float(a)
    if fb == 0.0:
        return float(b)
    if (fa > 0.0) == (fb > 0.0):
        raise ValueError(f'f({a!r}) and f({b!r}) must have different signs')
    # b is the best estimate, a the previous one, c the counterpoint (f(b), f(c) of
    # opposite sign); d the last step, e the one before
    c, fc = a, fa
    d = e = b - a
    for _ in range(maxiter):
        if (fb > 0.0) == (fc > 0.0):
            c, fc = a, fa
            d = e = b - a
        if abs(fc) < abs(fb):
            a, b, c = b, c, b
            fa, fb, fc = fb, fc, fb
        tol = 0.5 * (xtol + rtol * abs(b))
        half = 0.5 * (c - b)
        if abs(half) <= tol or fb == 0.0:
            return float(b)
        if abs(e) >= tol and abs(fa) > abs(fb):
            s = fb / fa
            if a == c:  # secant
                p = 2.0 * half * s
                q = 1.0 - s
            else:  # inverse quadratic interpolation
                q, r = fa / fc, fb / fc
                p = s * (2.0 * half * q * (q - r) - (b - a) * (r - 1.0))
                q = (q - 1.0) * (r - 1.0) * (s - 1.0)
            if p > 0.0:
                q = -q
            else:
                p = -p
            if 2.0 * p < min(3.0 * half * q - abs(tol * q), abs(e * q)):
                e, d = d, p / q
            else:
                d = e = half
        else:
            d = e = half
        a, fa = b, fb
        b += d if abs(d) > tol else math.copysign(tol, half)
        fb = float(f(b))
        if not math.isfinite(fb):
            raise ValueError(f'f is not finite at {b!r}')
    raise ValueError(f'no convergence in {maxiter} iterations')
