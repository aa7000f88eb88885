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

import math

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
def _earlier_impact(y, z, lo, hi, need, off_lo, off_hi, room, sharp, smooth, weights,
                    oversample, margin, impact_sharpness, least_top, blunt_after):
    """
    Time the first spike among ``lo .. hi - 1`` at least ``need`` deep as an impact.

    :param blunt_after: A-to-D time [samples] beyond which a spike need not be sharp
        (``inf``: it must always be).
    :returns: whether it times as a passage (sharp or later than ``blunt_after`` after A,
        A inside its window and before D, the smoothed height at A at least
        ``least_top``), and the timing (as :func:`_timed`).
    """
    first = first_spike(y, z, lo, hi, need)
    if first >= 0 and first - off_lo >= room:
        t = _timed(y, z, first, off_lo, off_hi, sharp, smooth, weights, oversample, margin)
        pd, vd, ratio, pa, va, where, top = t
        keen = ratio > impact_sharpness or pd - pa > blunt_after
        return keen and where == 0 and pa < pd and top >= least_top, t
    return False, (0.0, 0.0, 0.0, 0.0, 0.0, 0, 0.0)


@numba.njit(cache=True)
def _timed(y, z, i, off_lo, off_hi, sharp, smooth, weights, oversample, margin):
    """Time D and A for a candidate at record index ``i``; the sharpness with them."""
    pd, vd, narrow, pa, va, where, top = impact_and_destress(
        y, z, i, i - off_lo, i - off_hi, sharp, smooth, weights, oversample, margin)
    ref = z[int(np.round(pd))]
    if ref > -1e-300:
        ref = -1e-300
    return pd, vd, narrow / ref, pa, va, where, top


@numba.njit(cache=True)
def _median(values, n):
    """Median of ``values[:n]`` (the mean of the middle two for an even count)."""
    s = np.sort(values[:n])
    if n % 2:
        return s[n // 2]
    return (s[n // 2 - 1] + s[n // 2]) / 2.0


#: how far before A :func:`scan_passages` looks for an impact that makes A its overshoot [s]
BEFORE_A_SECONDS = 0.25e-3
#: outcome codes of :func:`scan_passages`: a passage, or why a candidate was rejected
PASSAGE, NO_ROOM, NO_DESTRESS, NOT_SHARP, NO_IMPACT, MERGED, EDGE, A_AFTER_D = range(8)


@numba.njit(cache=True)
def scan_passages(y, z, cand, noise, noise_z, last_d, sep, depths, n_depths, depth_median,
                  impact_fraction, off_lo, off_hi, room, sharp, smooth, weights, oversample,
                  margin, spike_len, share, sigmas, impact_sharpness, destress_sigma,
                  clear_sigma, corner, t_origin, y0, fs):
    """
    Decide the impact candidates of one scan, in order (the detector's inner loop).

    Indices are into the record ``y`` (high-passed) and ``z`` (spike-filtered). A
    candidate within ``sep`` of the last one taken, or shallower than
    ``impact_fraction`` of the recent passages' median depth, is skipped; each other is
    timed (D near it, A in its window), D moved to a first impact found earlier in the
    flight (at least ``share`` of its depth and ``sigmas[n]`` noise stds over ``n``
    samples), then rejected where its de-stress is under the noise, its spike not sharp
    this soon after A, A merged into D or on its window's edge, or A not before D.

    :param cand: record indices of the candidates, ascending.
    :param noise: the high-passed signal's noise std at each [m/s^2].
    :param noise_z: the spike-filtered signal's [m/s^2].
    :param last_d: record index of the last candidate taken (before this scan).
    :param depths: the recent passages' depths (32 slots) [m/s^2]; updated.
    :param room: least record index of an A window's first sample less its filters.
    :param corner: longest A-to-D time at which a spike that is not sharp is a re-loading
        corner [s] (``inf``: any).
    :returns: ``(m, code, which, pd, vd, ratio, pa, va, last_d, n_depths,
        depth_median)``: the ``m`` candidates decided, their outcome codes, indices into
        ``cand``, D and A (positions [samples] and values) and sharpness, then the state.
    """
    n = cand.size
    code = np.empty(n, np.int64)
    at = np.empty(n, np.int64)
    out_pd = np.empty(n)
    out_vd = np.empty(n)
    out_ratio = np.empty(n)
    out_pa = np.empty(n)
    out_va = np.empty(n)
    m = 0
    retry = -1      # the one candidate tried after a spike that was not sharp
    for c in range(n):
        i = cand[c]
        again = c == retry
        if i - last_d < sep and not again:
            continue
        if not z[i] < -impact_fraction * depth_median:
            continue
        if not again:
            last_d = i
        nz = noise[c]
        if i - off_lo < room:
            # (a retry, later than the spike it follows, always has room)
            code[m] = NO_ROOM
            at[m] = c
            out_pd[m] = i
            m += 1
            continue
        pd, vd, ratio, pa, va, where, top = _timed(y, z, i, off_lo, off_hi, sharp, smooth,
                                                   weights, oversample, margin)
        lo = int(np.ceil(pa)) + spike_len
        hi = i - 1
        if hi - lo >= 3 and lo >= 2:
            need = max(share * -z[i], sigmas[hi - lo] * noise_z[c])
            found, t = _earlier_impact(y, z, lo, hi, need, off_lo, off_hi, room, sharp,
                                       smooth, weights, oversample, margin,
                                       impact_sharpness, -np.inf, np.inf)
            if found:
                pd, vd, ratio, pa, va, where, top = t
        # an impact just before A: A is then the overshoot that impact left, D a bounce
        # behind it (its first impact under the recent depths' threshold): the impact
        # before A is D where a de-stress a passage would be taken with (destress_sigma
        # noise stds: a gear tone or a ring can make the robust noise level a quarter of
        # the de-stress) comes before it and it is sharp, or later after that de-stress
        # than a re-loading's corner (a broad mode the equaliser did not undo blunts it,
        # as it blunts every impact)
        hi = int(pa)
        lo = hi - int(BEFORE_A_SECONDS * fs)
        if hi - lo >= 3 and lo >= 2:
            need = max(share * -z[int(np.round(pd))], sigmas[hi - lo] * noise_z[c])
            found, t = _earlier_impact(y, z, lo, hi, need, off_lo, off_hi, room, sharp,
                                       smooth, weights, oversample, margin,
                                       impact_sharpness, destress_sigma * nz, corner * fs)
            if found:
                pd, vd, ratio, pa, va, where, top = t
        t_d = t_origin + (y0 + pd) / fs
        t_a = t_origin + (y0 + pa) / fs
        clear = top >= clear_sigma * nz
        if top < destress_sigma * nz * 0.7:
            outcome = NO_DESTRESS
        elif not ratio > impact_sharpness and t_d - t_a <= corner:
            outcome = NOT_SHARP if clear else NO_IMPACT
            if outcome == NOT_SHARP and not again:
                # the corner of a re-loading, or the overshoot a broad mode gives the
                # de-stress (a 0.2-damped 5-8 kHz housing: 85-140 us after A, 135-145
                # us before the impact, which the half-period skip then hid): the
                # deepest later candidate within the flight from this A, deeper than this
                # spike, is tried too
                limit = min(i + sep - 1, int(pa) + off_lo)
                retry = -1
                for c2 in range(c + 1, n):
                    if cand[c2] > limit:
                        break
                    if z[cand[c2]] < z[i] and (retry < 0 or z[cand[c2]] < z[cand[retry]]):
                        retry = c2
        elif where == 2:
            outcome = MERGED if clear else NO_IMPACT
        elif where == 1:
            outcome = EDGE
        elif not t_a < t_d:
            outcome = A_AFTER_D
        elif again and not t_d - t_a > corner:
            # a sharp spike this soon after A where a broad one came first: noise or a
            # bounce on the corner of a re-loading; the first spike stands
            outcome = NOT_SHARP
        else:
            outcome = PASSAGE
        if again:
            if outcome != PASSAGE:
                continue        # rejected too: the first rejection stands for the passage
            m -= 1              # it replaces the spike that was not sharp, no impact
            last_d = i
        code[m] = outcome
        at[m] = c
        out_pd[m] = pd
        out_vd[m] = vd
        out_ratio[m] = ratio
        out_pa[m] = pa
        out_va[m] = va
        if outcome == PASSAGE:
            if n_depths == depths.size:
                depths[:-1] = depths[1:].copy()
                depths[-1] = -vd
            else:
                depths[n_depths] = -vd
                n_depths += 1
            depth_median = _median(depths, n_depths)
        m += 1
    return (m, code[:m], at[:m], out_pd[:m], out_vd[:m], out_ratio[:m], out_pa[:m],
            out_va[:m], last_d, n_depths, depth_median)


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


@numba.njit(cache=True)
def first_impacts_and_destress(rows, zrows, lo_d, hi_d, fraction, floor, spike_len,
                               off_lo, off_hi, sharp, smooth, weights, oversample, margin):
    """
    Time the first impact D and the de-stress A of every row (an ensemble's resamples).

    Row by row as the ensemble times its average: D is the first spike of ``zrows`` in
    ``lo_d + 1 .. hi_d - 2`` at least ``fraction`` of the deepest there and ``floor``
    deep (:func:`first_spike`), else the deepest; then the row is high-passed again as
    the detector's ``time_events`` does and A searched from ``off_lo`` to ``off_hi``
    samples before D (:func:`impact_and_destress`).

    :param rows: the rows [m/s^2], ``(count, samples)``.
    :param zrows: their spike-filtered copies, the same shape [m/s^2].
    :param lo_d: first sample where D may lie.
    :param hi_d: one past the last.
    :param fraction: least depth of D as a share of the deepest spike there [1].
    :param floor: least depth of D [m/s^2].
    :param spike_len: the detector's moving-average length of its spike filter [samples].
    :param off_lo: samples from D back to the first sample where A may lie.
    :param off_hi: samples from D back to the last.
    :param sharp: see :func:`impact_and_destress`.
    :param smooth: see :func:`impact_and_destress`.
    :param weights: see :func:`impact_and_destress`.
    :param oversample: see :func:`impact_and_destress`.
    :param margin: see :func:`impact_and_destress`.
    :returns: ``(t_d, t_a)`` of each row [samples, fractional].
    """
    n_rows, n = rows.shape
    t_d = np.empty(n_rows)
    t_a = np.empty(n_rows)
    r = 3 * (spike_len - 1) // 2
    z = np.zeros(n)
    for b in range(n_rows):
        y = rows[b]
        zb = zrows[b]
        k_min = lo_d                    # the deepest sample (the first of equals)
        for j in range(lo_d + 1, hi_d):
            if zb[j] < zb[k_min]:
                k_min = j
        need = max(fraction * -zb[k_min], floor)
        k = first_spike(y, zb, lo_d + 1, hi_d - 1, need)
        if k < 0:
            k = k_min
        hp = highpass(y, spike_len)
        for i in range(hp.size):
            z[r + i] = hp[i]
        pd, vd, ratio, pa, va, where, top = _timed(y, z, k, off_lo, off_hi, sharp, smooth,
                                                   weights, oversample, margin)
        t_d[b] = pd
        t_a[b] = pa
    return t_d, t_a


@numba.njit(cache=True)
def decay_rows(env, mag, tops, seg, order, w, rise_factor):
    """
    First samples of the AR rows of every free decay after the peaks ``tops``.

    A decay runs from 3 samples after its peak to at most ``seg`` samples on (and 2
    before the next peak); it ends where ``env`` rises above ``rise_factor`` times its
    least value since the decay began, and the decay after that excitation's own peak
    (the largest ``mag`` within ``w`` samples of the rise) is taken too. Each decay of
    at least ``2 order`` samples gives rows starting at ``start .. stop - order - 1``.

    :param env: running maximum of ``mag`` over the next ``w`` samples.
    :param mag: absolute value of the signal.
    :param tops: peak samples, increasing.
    :param seg: longest decay [samples].
    :param order: AR order.
    :param w: samples of the envelope's running maximum.
    :param rise_factor: rise of the envelope that ends a decay [1].
    :returns: ``(starts, decays)``: the rows' first samples, in order, and the number of
        decays they come from.
    """
    n = mag.size
    lo = np.empty(n // max(order, 1) + tops.size + 1, dtype=np.int64)
    hi = np.empty_like(lo)
    count = 0
    total = 0
    for i in range(tops.size):
        end = tops[i] + 3 + seg
        nxt = tops[i + 1] - 2 if i + 1 < tops.size else n
        if nxt < end:
            end = nxt
        start = tops[i] + 3
        while end - start >= 2 * order:
            least = math.inf
            stop = end
            rose = False
            for j in range(start, end):
                if env[j] < least:
                    least = env[j]
                if env[j] > rise_factor * least:
                    stop = j
                    rose = True
                    break
            if stop - start >= 2 * order:
                lo[count] = start
                hi[count] = stop - order
                total += stop - order - start
                count += 1
            if not rose:
                break
            k = stop
            last = min(stop + w, n)
            for j in range(stop + 1, last):
                if mag[j] > mag[k]:
                    k = j
            start = k + 3
    out = np.empty(total, dtype=np.int64)
    m = 0
    for c in range(count):
        for v in range(lo[c], hi[c]):
            out[m] = v
            m += 1
    return out, count


@numba.njit(cache=True)
def sos_filter(sos, x, zi):
    """
    Filter by cascaded second-order sections, as ``scipy.signal.sosfilt`` does.

    The same transposed direct form II and order of operations, so the same results to the
    bit, without sosfilt's per-call checks and copies (a 0.25 s block at 51.2 kHz: 86 us
    against 160 us; the recursion, not the calls, bounds it).

    :param sos: sections ``(n, 6)`` with ``a0 = 1`` (scipy's ``output='sos'``).
    :param x: input [any unit].
    :param zi: section states ``(n, 2)``, not changed.
    :returns: ``(y, zf)``: the output [the input's unit] and the final states.
    """
    y = np.empty_like(x)
    z = zi.copy()
    for n in range(x.size):
        xc = x[n]
        for s in range(sos.shape[0]):
            xn = sos[s, 0] * xc + z[s, 0]
            z[s, 0] = sos[s, 1] * xc - sos[s, 4] * xn + z[s, 1]
            z[s, 1] = sos[s, 2] * xc - sos[s, 5] * xn
            xc = xn
        y[n] = xc
    return y, z


def compile_all() -> None:
    """Compile (or load from numba's cache) every kernel now, not on the first frame."""
    x = np.zeros(256)
    highpass(x, 5)
    sos_filter(np.array([[1.0, -2.0, 1.0, 1.0, -1.9, 0.9]]), x, np.zeros((1, 2)))
    weights = np.zeros((65, 14))
    resample(x, 0, np.ones(9), 2, 1, 4, 0, 16)
    first_spike(x, x, 2, 100, 1.0)
    impact_and_destress(x, x, 200, 100, 190, np.ones(13) / 13.0, np.ones(9) / 9.0, weights,
                        32, 8)
    scan_passages(x, x, np.zeros(0, np.int64), np.zeros(0), np.zeros(0), -10 ** 12, 10,
                  np.zeros(32), 0, 0.0, 0.5, 60, 4, 20, np.ones(13) / 13.0, np.ones(9) / 9.0,
                  weights, 32, 8, 5, 0.45, np.ones(64), 0.7, 3.0, 5.0, math.inf, 0.0, 0.0,
                  51200.0)
    first_impacts_and_destress(np.zeros((2, 256)), np.zeros((2, 256)), 150, 200, 0.35, 1.0, 5,
                               120, 20, np.ones(13) / 13.0, np.ones(9) / 9.0, weights, 32, 8)
    decay_rows(x, x, np.array([10, 100], dtype=np.int64), 60, 10, 12, 1.5)
