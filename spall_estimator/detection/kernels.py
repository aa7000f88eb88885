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
Compiled inner loops of the event detector (numba, cached on disk).

Pure functions of arrays and sample indices, no state: the detector keeps the stream,
these do the per-passage arithmetic that would otherwise cost tens of numpy calls.
"""

import numba
import numpy as np


@numba.njit(cache=True)
def lanczos_extreme(y, i, sign, weights, oversample):
    """
    Sub-sample extreme near sample ``i`` of a band-limited signal (windowed sinc).

    :param y: samples [any unit].
    :param i: index of the sample nearest the extreme.
    :param sign: +1.0 for a maximum, -1.0 for a minimum.
    :param weights: map from samples ``i - a .. i + a + 1`` to a grid of
        ``2 oversample + 1`` points from ``i - 1`` to ``i + 1``.
    :param oversample: grid points per sample.
    :returns: ``(position [samples, fractional], value)``.
    """
    n_grid, n_taps = weights.shape
    a = (n_taps - 2) // 2
    if i - a < 0 or i + a + 2 > y.size:
        return float(i), y[i]
    best = -np.inf
    j = 0
    vals = np.empty(n_grid)
    for g in range(n_grid):
        acc = 0.0
        for t in range(n_taps):
            acc += weights[g, t] * y[i - a + t]
        vals[g] = acc
        if sign * acc > best:
            best = sign * acc
            j = g
    step = 1.0 / oversample
    pos = -1.0 + j * step
    if 0 < j < n_grid - 1:
        y0 = sign * vals[j - 1]
        y1 = sign * vals[j]
        y2 = sign * vals[j + 1]
        den = y0 - 2.0 * y1 + y2
        if den != 0.0:
            pos += 0.5 * (y0 - y2) / den * step
    return i + pos, vals[j]


@numba.njit(cache=True)
def impact_and_destress(y, z, i_d, lo, hi, sharp, smooth, weights, oversample, margin):
    """
    Time the impact D near ``i_d`` and the de-stress maximum A in ``[lo, hi]``.

    Indices are into ``y`` (the high-passed signal) and ``z`` (its spike-filtered
    copy, on the same indices).

    :param y: high-passed acceleration [m/s^2].
    :param z: spike-filtered acceleration [m/s^2].
    :param i_d: sample of the impact candidate.
    :param lo: first sample where A may lie.
    :param hi: last sample where A may lie.
    :param sharp: narrower spike filter (odd length, symmetric) of the sharpness test.
    :param smooth: smoothing kernel (odd length, symmetric) applied before finding A.
    :param weights: windowed-sinc interpolation weights (see :func:`lanczos_extreme`).
    :param oversample: grid points per sample of ``weights``.
    :param margin: samples kept on each side of the A window for the interpolation.
    :returns: ``(t_d, v_d, narrow, t_a, v_a, where, top)``: D's position [samples] and
        depth, the narrow filter's depth at the sample nearest D, A's position and
        height, where A lies (0 inside the window, 1 on its first sample, 2 on its
        last: the de-stress runs into the impact) and the smoothed signal's sample
        value at A.
    """
    pd, vd = lanczos_extreme(z, i_d, -1.0, weights, oversample)
    k = int(np.round(pd))
    r = sharp.size // 2
    narrow = 0.0
    for t in range(sharp.size):
        narrow += sharp[t] * y[k - r + t]
    rs = smooth.size // 2
    n = hi - lo + 1 + 2 * margin
    sm = np.empty(n)
    for q in range(n):
        c = lo - margin + q
        acc = 0.0
        for t in range(smooth.size):
            acc += smooth[t] * y[c - rs + t]
        sm[q] = acc
    j = margin
    for q in range(margin, n - margin):
        if sm[q] > sm[j]:
            j = q
    where = 0
    if j == n - margin - 1:
        where = 2
    elif j == margin:
        where = 1
    pa, va = lanczos_extreme(sm, j, 1.0, weights, oversample)
    return pd, vd, narrow, lo - margin + pa, va, where, sm[j]


@numba.njit(cache=True)
def first_spike(y, z, lo, hi, need):
    """
    Find the earliest impact-like spike among samples ``lo .. hi - 1``.

    :param y: high-passed acceleration [m/s^2].
    :param z: its spike-filtered copy, on the same indices [m/s^2].
    :param lo: first sample searched (at least 2).
    :param hi: one past the last (at most ``len(z) - 1``).
    :param need: least depth of the spike [m/s^2].
    :returns: the index of the first local minimum of ``z`` (no higher than the sample
        before, lower than the one after) at least ``need`` deep where ``y[j] < y[j - 2]``,
        or -1.
    """
    for j in range(lo, hi):
        v = z[j]
        if -v >= need and v <= z[j - 1] and v < z[j + 1] and y[j] < y[j - 2]:
            return j
    return -1


@numba.njit(cache=True)
def _running_mean(x, length):
    out = np.empty(x.size - length + 1)
    acc = 0.0
    for i in range(length):
        acc += x[i]
    scale = 1.0 / length
    out[0] = acc * scale
    for i in range(length, x.size):
        acc += x[i] - x[i - length]
        out[i - length + 1] = acc * scale
    return out


@numba.njit(cache=True)
def highpass(x, length):
    """
    Signal minus three cascaded moving averages of ``length`` samples ('valid' mode).

    :param x: samples [any unit], at least ``3 (length - 1) + 1`` of them.
    :param length: samples per moving average (odd, so the delay is whole).
    :returns: ``x[delay + i] - base[i]`` for the ``x.size - 3 (length - 1)`` outputs,
        with ``delay = 3 (length - 1) / 2``.
    """
    base = _running_mean(_running_mean(_running_mean(x, length), length), length)
    delay = 3 * (length - 1) // 2
    out = np.empty(base.size)
    for i in range(base.size):
        out[i] = x[i + delay] - base[i]
    return out


@numba.njit(cache=True)
def resample(buf, buf0, taps, up, down, half, first, stop):
    """
    Compute outputs ``first .. stop - 1`` of a polyphase rational resampler.

    Output ``k`` is ``sum_j taps[k down + half - j up] x[j]`` over the inputs ``j`` the
    filter covers; inputs before the stream's start count as zero.

    :param buf: input samples ``x[buf0:]`` [any unit].
    :param buf0: stream index of ``buf[0]``.
    :param taps: the filter at the up-sampled rate (its gain includes ``up``).
    :param up: up-sampling factor.
    :param down: down-sampling factor.
    :param half: the filter's delay at the up-sampled rate [samples].
    :param first: first output index.
    :param stop: one past the last output index.
    :returns: the outputs.
    """
    out = np.zeros(stop - first)
    ntap = taps.size
    for i in range(stop - first):
        c = (first + i) * down + half
        lo = c - (ntap - 1)
        j_lo = -((-lo) // up)
        if j_lo < buf0:
            j_lo = buf0
        j_hi = c // up
        acc = 0.0
        for j in range(j_lo, j_hi + 1):
            acc += taps[c - j * up] * buf[j - buf0]
        out[i] = acc
    return out


def compile_all() -> None:
    """Compile (or load from numba's cache) every kernel now, not on the first frame."""
    x = np.zeros(256)
    highpass(x, 5)
    weights = np.zeros((65, 14))
    resample(x, 0, np.ones(9), 2, 1, 4, 0, 16)
    first_spike(x, x, 2, 100, 1.0)
    impact_and_destress(x, x, 200, 100, 190, np.ones(13) / 13.0, np.ones(9) / 9.0, weights,
                        32, 8)
