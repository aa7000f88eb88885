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
Ensemble timing of A and D for streams whose single passages drown in noise.

Where the noise hides the single passages' events, the passages still repeat: one
impact every ball-pass period (known from the speed, within the cage's slip), each the
strongest event of its period and each the same response of the measurement chain.
The :class:`ImpactTracker`

1. scores every sample by how much the signal around it looks like a passage's impact:
   at first the depth of a sharp negative spike (the detector's spike filter), then,
   once passages have been aligned, a filter matched to their ensemble average (which
   uses the de-stress, the impact and the ringing after it), in units of the score's
   robust noise;
2. finds the sequence of impacts, one per ball-pass period, that maximises the summed
   score minus a Gaussian penalty on each spacing's departure from the period (the
   dynamic programme of beat tracking, Ellis 2007, on a continuous time line), decided a
   few periods behind the newest sample;
3. keeps the high-passed signal around each impact, aligned on it, in a ring buffer of
   the latest passages.

:func:`time_ensemble` times A and D on the buffer's average exactly as the detector
times a single passage (its noise falls as the square root of the count) and resamples
the passages (bootstrap) for an interval and for a test of whether the events stand out
of the ensemble's own noise.
"""

from __future__ import annotations

from dataclasses import dataclass
import functools
import math
from typing import Callable

import numba
import numpy as np
import numpy.typing as npt
from scipy.ndimage import correlate1d
from scipy.signal import fftconvolve

from spall_estimator.detection import kernels
from spall_estimator.detection.detector import hann, mad


@dataclass(frozen=True)
class EnsembleSettings:
    """
    Tuning of the impact tracker and the ensemble's timing.

    :param enabled: track impacts and keep the ensemble at all [bool].
    :param slip: std of a passage's spacing as a fraction of the ball-pass period (the
        cage's slip and the speed's error) [1].
    :param lag_periods: ball-pass periods between the newest sample and the impacts the
        tracker decides on [1].
    :param batch_seconds: stream time gathered before the tracker advances [s].
    :param max_passages: passages kept in the ensemble [1].
    :param template_after: passages aligned before the matched filter replaces the spike
        score [1].
    :param template_seconds: stream time between refreshes of the matched filter [s].
    :param post_seconds: signal kept after each impact [s].
    :param bootstrap: resamples of the ensemble for the interval and the test [1].
    :param min_passages: passages the ensemble needs before it gives a width [1].
    :param destress_snr: least height of the ensemble's de-stress over the bootstrap
        spread of that height [1].
    :param max_spread: widest bootstrap spread (std) of the A-to-D time accepted, as a
        fraction of that time [1].
    :param fit_top: time A on the ensemble by a quartic over its top half [bool].
    :param min_snr: least depth of the ensemble's impact over the stream's noise std [1]:
        passages aligned on the impacts give at least the impacts' depth (and noise
        aligned on its own extremes about 2), alignment that slid off the impacts less.
    :param null_quantile: a passage counts as aligned on its impact where its score
        exceeds this quantile of the scores noise alone gives (see
        :meth:`ImpactTracker.scores`) [1].
    :param min_aligned: least share of the passages aligned so [1]: passages aligned on
        the noise next to their impacts weaken the first impact in the average more than
        the one aligned on, and the first impact is D.
    :param mf_margin: a single passage's matched-filter signal-to-noise ratio must exceed
        the highest that noise reaches in the tracker's search window (about
        ``sqrt(2 ln(samples))``) by this much [1], so the passages can be aligned one by
        one.
    :param null_factor: the average's impact must be this many times deeper than the
        spike of its counterparts without an impact (:meth:`ImpactTracker.null_passages`)
        [1].
    """

    enabled: bool = True
    slip: float = 0.02
    lag_periods: int = 6
    batch_seconds: float = 0.08
    max_passages: int = 1000
    template_after: int = 32
    template_seconds: float = 1.0
    post_seconds: float = 0.6e-3
    bootstrap: int = 100
    min_passages: int = 48
    destress_snr: float = 8.0
    max_spread: float = 0.02
    fit_top: bool = True
    min_snr: float = 1.0
    null_quantile: float = 0.99
    min_aligned: float = 0.8
    mf_margin: float = 2.5
    null_factor: float = 1.5

    def __post_init__(self) -> None:
        """Check the values."""
        for name in ('slip', 'batch_seconds', 'template_seconds', 'post_seconds',
                     'destress_snr', 'max_spread'):
            v = getattr(self, name)
            if not (v > 0.0 and math.isfinite(v)):
                raise ValueError(f'ensemble {name} must be a positive number, got {v!r}')
        for name in ('lag_periods', 'max_passages', 'template_after', 'bootstrap',
                     'min_passages'):
            if getattr(self, name) < 1:
                raise ValueError(f'ensemble {name} must be at least 1, '
                                 f'got {getattr(self, name)!r}')


@numba.njit(cache=True, inline='always')
def _window(t, period, half, first):
    """Predecessors of sample ``t``: within ``half`` of ``t - period``, from ``first``."""
    c = t - period
    lo = int(math.floor(c)) - half
    hi = int(math.ceil(c)) + half
    return max(lo, first), min(hi, t - 1)


@numba.njit(cache=True)
def track_direct(score, delta, back, start, stop, first, period, half, inv2var):
    """
    Advance the impact-sequence programme over samples ``start .. stop - 1``, directly.

    The reference of :func:`track` (the same arguments and results): every predecessor
    of every sample is tried, ``2 half + 1`` operations a sample.
    """
    for t in range(start, stop):
        lo, hi = _window(t, period, half, first)
        best = -np.inf
        arg = -1
        for u in range(lo, hi + 1):
            d = t - u - period
            v = delta[u] - d * d * inv2var
            if v > best:
                best = v
                arg = u
        if arg < 0:
            delta[t] = score[t]
            back[t] = -1
        else:
            delta[t] = score[t] + best
            back[t] = arg


@numba.njit(cache=True)
def track(score, delta, back, start, stop, first, period, half, inv2var):
    """
    Advance the impact-sequence programme over samples ``start .. stop - 1``.

    ``delta[t]`` is the best summed score of a sequence of impacts ending with one at
    ``t``: ``score[t]`` plus the best ``delta[u] - (t - u - period)^2 inv2var`` over the
    predecessors ``u`` within ``half`` samples of ``t - period``; ``back[t]`` is that
    ``u`` (-1 where a sequence starts).

    The max-plus step is a distance transform of parabolas (Felzenszwalb and
    Huttenlocher, 2012): for a run of targets shorter than ``period - half`` (so their
    predecessors are all known), the upper envelope of the predecessors' parabolas is
    built once and walked with the targets, a few operations a sample instead of
    ``2 half + 1``. A target whose envelope maximum lies outside its own window (a far
    predecessor much higher) is done directly, so the results are those of
    :func:`track_direct`.

    :param score: score of an impact at each sample [noise stds].
    :param delta: best sequence scores (written from ``start``).
    :param back: predecessors (written from ``start``).
    :param start: first sample to compute.
    :param stop: one past the last.
    :param first: first sample a sequence may use (the start of the stream).
    :param period: expected spacing of the impacts [samples, fractional].
    :param half: half-width of the predecessors' window [samples].
    :param inv2var: weight of the squared spacing error [1/samples^2].
    """
    run = int(period) - half - 1
    if run < 8 or inv2var <= 0.0:
        track_direct(score, delta, back, start, stop, first, period, half, inv2var)
        return
    size = run + 2 * half + 4
    env = np.empty(size, dtype=np.int64)   # the envelope's parabolas (predecessors)
    cut = np.empty(size + 1)               # where each takes over [samples from lo]
    t = start
    while t < stop:
        t1 = min(stop, t + run)
        lo = max(first, int(math.floor(t - period)) - half)
        hi = min(int(math.ceil(t1 - 1 - period)) + half, t - 1)
        k = -1
        if lo <= hi:
            # upper envelope of delta[u] - w (x - u)^2, in coordinates from lo
            k = 0
            env[0] = lo
            cut[0] = -np.inf
            cut[1] = np.inf
            for q in range(lo + 1, hi + 1):
                fq = -delta[q] + inv2var * (q - lo) * (q - lo)
                while True:
                    p = env[k]
                    fp = -delta[p] + inv2var * (p - lo) * (p - lo)
                    x = (fq - fp) / (2.0 * inv2var * (q - p))
                    # cut[0] is -inf: the loop ends at k = 0 (also for a NaN score)
                    if x > cut[k] or k == 0:
                        break
                    k -= 1
                k += 1
                env[k] = q
                cut[k] = x
                cut[k + 1] = np.inf
        m = 0
        for tt in range(t, t1):
            wlo, whi = _window(tt, period, half, first)
            if wlo > whi or k < 0:
                delta[tt] = score[tt]
                back[tt] = -1
                continue
            xc = tt - period - lo
            while m < k and cut[m + 1] < xc:
                m += 1
            u = env[m]
            if wlo <= u <= whi:
                d = tt - u - period
                delta[tt] = score[tt] + (delta[u] - d * d * inv2var)
                back[tt] = u
            else:
                track_direct(score, delta, back, tt, tt + 1, first, period, half, inv2var)
        t = t1


#: a matched filter is applied directly while its taps times the batch's samples stay
#: under this, by FFT beyond (a 318-tap template costs the same both ways on a 4096-sample
#: batch, 1.1 ms direct and 0.7 ms by FFT on 12800 samples, 2.9 and 1.6 ms on 32768) [1]
DIRECT_PRODUCT = 1_300_000


def matched_filter(y: npt.ArrayLike, h: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """
    Correlate a signal with a template, directly or by FFT, whichever is the quicker.

    :param y: signal [m/s^2].
    :param h: template, no longer than ``y`` [1].
    :returns: ``sum_j y[i + j] h[j]`` for the ``y.size - h.size + 1`` whole overlaps
        (``np.correlate(y, h, 'valid')``) [m/s^2].
    :raises ValueError: for an empty template or one longer than the signal.
    """
    y = np.asarray(y, dtype=np.float64)
    h = np.asarray(h, dtype=np.float64)
    if h.size == 0 or h.size > y.size:
        raise ValueError(f'matched_filter needs 1 to {y.size} taps, got {h.size}')
    if h.size * y.size <= DIRECT_PRODUCT:
        return np.correlate(y, h, mode='valid')
    return fftconvolve(y, h[::-1], mode='valid')


class ImpactTracker:
    """
    Follow the impacts through the stream and keep the passages aligned on them.

    :param sample_rate: rate of the high-passed samples it is given [Hz].
    :param spike: the detector's spike filter (identity minus a smoothing, odd length),
        whose negative output scores impacts before the matched filter exists.
    :param settings: tuning.
    """

    def __init__(self, sample_rate: float, spike: npt.NDArray[np.float64],
                 settings: EnsembleSettings | None = None) -> None:
        self.fs = float(sample_rate)
        self.settings = settings or EnsembleSettings()
        self._spike = np.asarray(spike, dtype=np.float64)
        self.clear()

    # ---------------------------------------------------------------- state
    def clear(self) -> None:
        """Forget the stream and the ensemble."""
        self._pre = 0
        self._post = 0
        self._ref_hz = math.nan        # speed the passages' geometry was set for [Hz]
        self._hz = math.nan            # speed of the latest call [Hz]
        self._segs = np.zeros((0, 0))
        self._nulls = np.zeros((0, 0))
        self._seg_t = np.zeros(0)
        self._seg_hz = np.zeros(0)
        self._seg_score = np.zeros(0)
        self._seg_null = np.zeros(0)
        self._count = 0
        self._head = 0
        self._total = 0
        self._template: npt.NDArray[np.float64] | None = None
        self._template_at = -math.inf
        self._spacings: list[float] = []
        self._window = 0
        self.reset()

    def reset(self) -> None:
        """Break the time line (a gap, a restart); the aligned passages are kept."""
        self._y = np.zeros(0)          # high-passed samples from index _b0
        self._b0: int | None = None
        self._score = np.zeros(0)      # on the same indices, up to _scored
        self._delta = np.zeros(0)
        self._back = np.zeros(0, dtype=np.int64)
        self._scored = 0               # absolute index: samples scored below it
        self._first = 0                # absolute index where the sequence may start
        self._last = -10 ** 12         # absolute index of the last impact taken
        self._origin = 0.0             # stream time of absolute index 0 [s]

    @property
    def count(self) -> int:
        """Passages in the ensemble [1]."""
        return self._count

    @property
    def window(self) -> int:
        """Give the samples of the search window per impact (0 before the first search)."""
        return self._window

    @property
    def total(self) -> int:
        """Passages taken since the tracker was made [1]."""
        return self._total

    @property
    def pre(self) -> int:
        """Give the samples kept before each impact [1]."""
        return self._pre

    @property
    def slip_factor(self) -> float:
        """Measured spacing of the impacts over the nominal ball-pass period [1]."""
        return float(np.median(self._spacings)) if len(self._spacings) >= 8 else 1.0

    def passages(self, since: float = -math.inf, near_hz: float = math.nan
                 ) -> npt.NDArray[np.float64]:
        """
        Give the aligned passages, oldest first.

        :param since: only those whose impact is at or after this stream time [s].
        :param near_hz: only those taken at a shaft speed within :data:`SPEED_SHARE` of
            this one [Hz] (NaN: at any speed).
        :returns: array ``(count, pre + post)`` [m/s^2]; the impact at column ``pre``.
        """
        return self._rows(self._segs, since, near_hz)

    def _rows(self, rows: npt.NDArray[np.float64], since: float, near_hz: float
              ) -> npt.NDArray[np.float64]:
        """
        Give the kept rows of a buffer of passages, oldest first.

        The buffers hold each passage twice, at its ring row and ``capacity`` rows on
        (:meth:`_keep`), so the latest passages are consecutive rows: where those kept are
        the newest ones, a read-only view of them (a window of 1000 passages is 2.5 MB a
        copy), else a copy.
        """
        order, keep = self._order(since, near_hz)
        n = order.size
        m = int(np.count_nonzero(keep))
        if m and keep[n - m:].all():
            start = int(order[n - m])
            view = rows[start:start + m]
            view.flags.writeable = False
            return view
        return rows[order[keep]]

    def _order(self, since: float, near_hz: float
               ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
        """Ring rows of the passages, oldest first, and which are at or after ``since``."""
        n = self._count
        order = (np.arange(n) + (self._head - n)) % max(self._seg_t.size, 1)
        keep = self._seg_t[order] >= since
        if math.isfinite(near_hz):
            keep &= np.abs(self._seg_hz[order] - near_hz) <= SPEED_SHARE * near_hz
        return order, keep

    def _kept(self, since: float = -math.inf, near_hz: float = math.nan
              ) -> npt.NDArray[np.int64]:
        """Ring-buffer rows of the passages at or after ``since`` [s], oldest first."""
        order, keep = self._order(since, near_hz)
        return order[keep]

    def speeds(self, since: float = -math.inf, near_hz: float = math.nan
               ) -> npt.NDArray[np.float64]:
        """
        Give the shaft speed each passage was taken at, as :meth:`passages` selects them.

        :param since: see :meth:`passages` [s].
        :param near_hz: see :meth:`passages` [Hz].
        :returns: speeds [Hz], oldest first.
        """
        return self._seg_hz[self._kept(since, near_hz)]

    def null_passages(self, since: float = -math.inf, near_hz: float = math.nan
                      ) -> npt.NDArray[np.float64]:
        """
        Give the signal half a period after each impact, aligned on its best score there.

        Noise aligned on its own extremes averages to a spike of its own (the
        Einstein-from-noise effect): these are the passages' counterparts without an
        impact, aligned the same way, whose average shows how deep that spike is.

        :param since: only those whose impact is at or after this stream time [s].
        :param near_hz: see :meth:`passages` [Hz].
        :returns: array ``(count, pre + post)`` [m/s^2].
        """
        return self._rows(self._nulls, since, near_hz)

    def times(self) -> npt.NDArray[np.float64]:
        """Stream times of the ensemble's impacts, oldest first [s]."""
        return self._seg_t[self._kept()]

    def scores(self, since: float = -math.inf, near_hz: float = math.nan
               ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """
        How clearly each passage's impact was found, against noise alone.

        :param since: only passages whose impact is at or after this stream time [s].
        :param near_hz: see :meth:`passages` [Hz].
        :returns: ``(score, null)`` per passage, oldest first [noise stds]: the score at
            the impact taken, and the highest score in a window as wide as the tracker's
            half a ball-pass period later, where no impact is.
        """
        keep = self._kept(since, near_hz)
        return self._seg_score[keep], self._seg_null[keep]

    # --------------------------------------------------------------- stream
    def process(self, i0: int, y: npt.NDArray[np.float64], origin: float, shaft_hz: float,
                ball_pass_hz: float, tti_max: float) -> None:
        """
        Consume high-passed samples.

        :param i0: index of ``y[0]`` in the detector's stream.
        :param y: high-passed acceleration [m/s^2].
        :param origin: stream time of index 0 [s].
        :param shaft_hz: shaft speed [Hz].
        :param ball_pass_hz: ball-pass frequency of the outer race at that speed [Hz].
        :param tti_max: longest A-to-D time searched [s].
        """
        if not self.settings.enabled or y.size == 0:
            return
        jump = math.isfinite(self._hz) and abs(shaft_hz / self._hz - 1.0) > SPEED_SHARE
        self._hz = float(shaft_hz)
        if jump or not (math.isfinite(self._ref_hz)
                        and abs(shaft_hz / self._ref_hz - 1.0) <= DRIFT_SHARE):
            # a new operating point (the speed stepped, or drifted beyond what the
            # passages' length was set for): its passages do not average with the old ones
            self._ref_hz = float(shaft_hz)
            # (a drift of DRIFT_SHARE lengthens the widest flights into the room kept for
            # a bounce, by 0.5 of its 1.5 ms at 10 Hz)
            self._pre = int(math.ceil((tti_max + BOUNCE_SECONDS) * self.fs)) + 32
            self._post = int(math.ceil(self.settings.post_seconds * self.fs)) + 16
            cap = self.settings.max_passages
            # each passage twice: see _rows
            self._segs = np.zeros((2 * cap, self._pre + self._post))
            self._nulls = np.zeros((2 * cap, self._pre + self._post))
            self._seg_t = np.full(cap, -math.inf)
            self._seg_hz = np.full(cap, math.nan)
            self._seg_score = np.zeros(cap)
            self._seg_null = np.zeros(cap)
            self._count = self._head = 0
            self._template = None
            self._spacings = []
            self.reset()
        if self._b0 is not None and i0 != self._b0 + self._y.size:
            self.reset()
        if self._b0 is None:
            self._b0 = i0
            self._scored = self._first = i0 + self._pre
        self._origin = origin
        self._y = np.concatenate([self._y, y])
        end = self._b0 + self._y.size - self._post   # samples scorable below this
        if end - self._scored >= self.settings.batch_seconds * self.fs:
            self._advance(end, self.fs / ball_pass_hz)

    def _scores(self, lo: int, hi: int) -> npt.NDArray[np.float64]:
        """Raw scores of samples ``lo .. hi - 1`` (absolute indices)."""
        b0 = self._b0
        if self._template is None:
            r = self._spike.size // 2
            seg = self._y[lo - r - b0:hi + r - b0]
            return -np.correlate(seg, self._spike, mode='valid')
        seg = self._y[lo - self._pre - b0:hi + self._post - b0]
        return matched_filter(seg, self._template)[:hi - lo]

    def _advance(self, end: int, nominal: float) -> None:
        s = self.settings
        b0 = self._b0
        if self._template is None and self._count >= s.template_after or \
                self._template is not None and \
                (end - self._template_at) / self.fs >= s.template_seconds:
            self._refresh_template(end)
        raw = self._scores(self._scored, end)
        noise = 1.4826 * mad(raw[::2]) if raw.size >= 64 else 0.0
        score = raw / max(noise, 1e-300)
        # a sample that is not a number (a broken frame) scores as noise
        score[~np.isfinite(score)] = 0.0
        period = nominal * self.slip_factor
        n = end - b0
        grow = n - self._score.size
        self._score = np.concatenate([self._score, np.zeros(grow)])
        self._delta = np.concatenate([self._delta, np.zeros(grow)])
        self._back = np.concatenate([self._back, np.full(grow, -1, dtype=np.int64)])
        self._score[self._scored - b0:n] = score
        half = int(math.ceil(4.0 * s.slip * period)) + 2
        self._window = 2 * half + 1
        inv2var = 0.5 / (s.slip * period) ** 2
        track(self._score, self._delta, self._back, self._scored - b0, n, self._first - b0,
              period, half, inv2var)
        self._scored = end
        self._commit(end, period, nominal, half)
        self._trim(end, period, half)

    def _commit(self, end: int, period: float, nominal: float, half: int) -> None:
        b0 = self._b0
        tail = max(self._first, end - int(period)) - b0
        if end - b0 <= tail:
            return
        t = tail + int(np.argmax(self._delta[tail:end - b0]))
        path = []
        limit = self._last + 0.5 * period - b0
        while t >= 0 and t > limit:
            path.append(t)
            t = int(self._back[t])
        decided = end - self.settings.lag_periods * period - b0
        for t in reversed(path):
            if t > decided:
                break
            i = t + b0
            lo = t - self._pre
            mid = t + int(0.5 * period)
            if lo >= 0 and mid + half + self._post < self._score.size:
                u = mid - half + int(np.argmax(self._score[mid - half:mid + half + 1]))
                self._keep(self._y[lo:t + self._post], self._origin + i / self.fs,
                           float(self._score[t]), float(self._score[u]),
                           self._y[u - self._pre:u + self._post])
            if self._last > 0 and abs(i - self._last - period) < 0.25 * period:
                self._spacings = (self._spacings + [(i - self._last) / nominal])[-64:]
            self._last = i

    def _keep(self, seg: npt.NDArray[np.float64], t: float, score: float, null: float,
              null_seg: npt.NDArray[np.float64]) -> None:
        cap = self._seg_t.size
        row = self._head % cap
        self._segs[row] = self._segs[row + cap] = seg
        self._nulls[row] = self._nulls[row + cap] = null_seg
        self._seg_t[row] = t
        self._seg_hz[row] = self._hz
        self._seg_score[row] = score
        self._seg_null[row] = null
        self._head = (self._head + 1) % cap
        self._count = min(self._count + 1, cap)
        self._total += 1

    def _refresh_template(self, end: int) -> None:
        segs = self.passages()
        if segs.shape[0] < self.settings.template_after:
            return
        h = segs.mean(axis=0)
        h -= h.mean()
        norm = float(np.sqrt(np.dot(h, h)))
        if norm > 0.0:
            self._template = h / norm
        self._template_at = end

    def _trim(self, end: int, period: float, half: int) -> None:
        keep = int((self.settings.lag_periods + 3) * period) + half + self._pre + self._post
        cut = self._y.size - keep
        if cut > 0:
            self._y = self._y[cut:]
            self._score = self._score[cut:]
            self._delta = self._delta[cut:]
            back = self._back[cut:]
            self._back = np.where(back >= cut, back - cut, -1)
            self._b0 += cut
            # the scores only matter relative to each other
            self._delta -= float(self._delta[-1]) if self._delta.size else 0.0


#: passages average together while their shaft speeds are within this share of each
#: other's (the ensemble's, see :meth:`ImpactTracker.passages`), and a step of the speed
#: larger than this between two calls starts the tracker anew [1]: a flight's time
#: follows the speed, so a passage 5% slower smears A by 5% of the A-to-D time
SPEED_SHARE = 0.05
#: a speed drifting slowly further than this share from the one the passages' length was
#: set for starts the tracker anew [1] (the shaft of a machine wanders by a few % around
#: its set speed; restarting at every 5% lost the ensemble of a shaft drifting by 3%)
DRIFT_SHARE = 0.1
#: an impact may follow the first one by up to this much and be the deeper: the ensemble
#: keeps room for it before the alignment, and D is the first of them [s]
BOUNCE_SECONDS = 1.5e-3

#: the top of the de-stress fitted for A: where the average is above this share of its
#: maximum [1]
TOP_LEVEL = 0.5

#: smoothing of the average before A is found: a Gaussian of one sample's std, as the
#: detector's default
_SMOOTH = np.exp(-0.5 * np.arange(-4, 5) ** 2.0)
_SMOOTH /= _SMOOTH.sum()


def _smoothed(rows: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Rows convolved with :data:`_SMOOTH` ('same' length, zero beyond the ends)."""
    return correlate1d(rows, _SMOOTH, axis=1, mode='constant')


def _top(sm: npt.NDArray[np.float64], j: int, level: float) -> tuple[int, int]:
    """Give the samples around the maximum ``j`` where ``sm`` stays above ``level`` of it."""
    lo, hi = j, j
    floor = level * sm[j]
    while lo - 1 >= 0 and sm[lo - 1] >= floor:
        lo -= 1
    while hi + 1 < sm.size and sm[hi + 1] >= floor:
        hi += 1
    return lo, hi + 1


def _vertices(rows: npt.NDArray[np.float64], centres: npt.NDArray[np.int64], lo: int,
              hi: int) -> npt.NDArray[np.float64]:
    """
    Maxima of quartics fitted by least squares to each row over ``centre + lo .. centre + hi``.

    The whole top of a broad de-stress times its maximum; the sample the noise raises
    most does not. One design matrix serves every row (the spans have one length), so the
    fits are one product [samples].

    :param rows: signals ``(count, samples)``.
    :param centres: each row's maximum sample.
    :param lo: first sample of the span relative to the centre (negative).
    :param hi: one past its last, relative to the centre.
    :returns: each row's fitted maximum (the centre itself where the span leaves the row).
    """
    u = np.arange(lo, hi, dtype=np.float64)
    design = np.vander(u, 5)
    solve = np.linalg.pinv(design)
    grid = np.linspace(u[0], u[-1], 40 * u.size + 1)
    on_grid = np.vander(grid, 5)
    out = centres.astype(np.float64)
    idx = centres[:, None] + np.arange(lo, hi)[None, :]
    ok = (idx[:, 0] >= 0) & (idx[:, -1] < rows.shape[1])
    if ok.any():
        data = np.take_along_axis(rows[ok], idx[ok], axis=1)
        fitted = (data @ solve.T) @ on_grid.T
        out[ok] = centres[ok] + grid[np.argmax(fitted, axis=1)]
    return out


@dataclass(frozen=True)
class EnsembleTiming:
    """
    A and D timed on the ensemble of aligned passages.

    :param count: passages averaged [1].
    :param tti_ad: A-to-D time of the average [s].
    :param tti_boot: A-to-D times of the bootstrap averages [s].
    :param destress_snr: height of the average's de-stress over its bootstrap spread [1].
    :param impact: depth of the average's impact (high-passed) [m/s^2].
    :param where: where A lies in its window (0 inside, 1 first sample, 2 last).
    :param resolved: whether the events stand out of the ensemble's noise [bool].
    :param mf_snr: a single passage's matched-filter signal-to-noise ratio, estimated
        from the average's energy less its noise's, over the stream's noise [1].
    :param null_depth: depth of the spike that noise aligned the same way averages to
        [m/s^2] (NaN untested).
    :param sharpness: the average's impact seen through the detector's narrow filter over
        through its spike filter [1] (see ``DetectorSettings.impact_sharpness``).
    :param aligned: share of the passages whose score exceeds the noise's
        ``null_quantile`` score [1] (NaN untested).
    """

    count: int
    tti_ad: float
    tti_boot: npt.NDArray[np.float64]
    destress_snr: float
    impact: float
    where: int
    resolved: bool
    aligned: float = math.nan
    mf_snr: float = math.nan
    null_depth: float = math.nan
    sharpness: float = math.nan


def _first_impact(y: npt.NDArray[np.float64], z: npt.NDArray[np.float64], lo: int, hi: int,
                  fraction: float, floor: float) -> int:
    """
    Find the first impact in ``z[lo:hi]``, as the detector takes D.

    It is the earliest local minimum of the spike-filtered ``z`` at least ``fraction`` of
    the deepest there deep, deeper than ``floor``, where the acceleration ``y`` falls (the
    impact strikes the ring downwards; the flank of a narrow de-stress is no impact).
    """
    seg = z[lo:hi]
    k = kernels.first_spike(np.ascontiguousarray(y, dtype=np.float64),
                            np.ascontiguousarray(z, dtype=np.float64), lo + 1, hi - 1,
                            max(fraction * float(-seg.min()), floor))
    return k if k >= 0 else lo + int(np.argmin(seg))


#: where the tracker aligned the passages on an impact after D, an earlier impact of their
#: average tried for D must be at least this share of the deepest [1] ...
EARLIER_SHARE = 0.1
#: ... and this many times the floor D must pass (five of the average's noise stds): an
#: impact the wandering alignment smeared, not a ripple a realignment would sharpen [1]
EARLIER_FLOORS = 2.0
#: earlier impacts tried, earliest first [1]
REALIGN_TRIES = 4
#: each passage may move this far when realigned on an earlier impact [samples]
REALIGN_REACH = 3
#: half the span of the average around that impact matched in each passage [samples]
REALIGN_HALF = 3


def _best_shifts(x: npt.NDArray[np.float64], tmpl: npt.NDArray[np.float64], lo: int,
                 reach: int) -> npt.NDArray[np.int64]:
    """Give each row's shift within ``reach`` that best matches ``tmpl`` at ``x[:, lo:]``."""
    m = tmpl.size
    vals = np.stack([x[:, lo + s:lo + s + m] @ tmpl for s in range(-reach, reach + 1)])
    return np.argmax(vals, axis=0) - reach


def _shifted(x: npt.NDArray[np.float64], shifts: npt.NDArray[np.int64]
             ) -> npt.NDArray[np.float64]:
    """Give the rows of ``x`` moved left by ``shifts`` samples (the ends repeat the edge)."""
    m = x.shape[1]
    out = np.empty_like(x)
    # (a few distinct shifts: one slice copy each, not an index per element)
    for s in np.unique(shifts).tolist():
        rows = shifts == s
        part = x[rows]
        if s > 0:
            part = np.concatenate([part[:, s:], np.repeat(part[:, -1:], s, axis=1)], axis=1)
        elif s < 0:
            part = np.concatenate([np.repeat(part[:, :1], -s, axis=1), part[:, :m + s]],
                                  axis=1)
        out[rows] = part
    return out


def _shifted_mean(x: npt.NDArray[np.float64], shifts: npt.NDArray[np.int64], reach: int
                  ) -> npt.NDArray[np.float64]:
    """Give the mean of :func:`_shifted` rows (``|shifts| <= reach``), without making them."""
    groups = (shifts[None, :] == np.arange(-reach, reach + 1)[:, None]).astype(np.float64)
    sums = groups @ x
    return _shifted(sums, np.arange(-reach, reach + 1)).sum(axis=0) / x.shape[0]


def _realigned(x: npt.NDArray[np.float64], mean: npt.NDArray[np.float64],
               z: npt.NDArray[np.float64], k: int, nulls: npt.NDArray[np.float64] | None,
               window: tuple[int, int], floor: float, kern: npt.NDArray[np.float64],
               fraction: float, null_factor: float
               ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64] | None] | None:
    """
    Realign the passages on the first impact where the tracker aligned them on a later one.

    The tracker aligns each passage on its best match, often an impact after D and
    deeper than D (in the general model at 10 rps one 0.6-0.9 ms after D, 1.5 times as
    deep), whose delay after D wanders from passage to passage: it follows the speed (on a
    drifting shaft the average takes passages within 5% of it) and the ball's bounce. D,
    smeared in the average, then falls under the share of the deepest it needs and the
    later impact is timed (+18% in width). Each earlier impact of the average (its spike
    at least EARLIER_SHARE of the deepest and EARLIER_FLOORS floors deep), earliest first,
    is tried: every passage moves by at most REALIGN_REACH samples onto its best match to
    the average around that impact. The realignment is taken where that impact is then
    the average's first and deepest, and ``null_factor`` times as deep as the spike the
    passages' counterparts without an impact (``nulls``) average to when moved the same
    way (a realignment sharpens noise into a spike of its own); those move with the
    passages, so that the ensemble's later test against them compares like with like.

    :param x: passages ``(count, samples)`` [m/s^2].
    :param mean: their average [m/s^2].
    :param z: the average through the detector's spike filter ``kern`` [m/s^2].
    :param k: the first impact found in it (the column D is taken at).
    :param nulls: the passages' counterparts without an impact, shaped as ``x``, or None
        (not tested).
    :param window: columns ``(lo, hi)`` searched for D.
    :param floor: depth D must pass [m/s^2].
    :param kern: the detector's spike filter.
    :param fraction: share of the deepest spike the first impact must reach [1].
    :param null_factor: see ``EnsembleSettings.null_factor`` [1].
    :returns: the passages and their counterparts realigned, or None (left as they are).
    """
    lo_d, hi_d = window
    need = max(EARLIER_SHARE * float(-z[lo_d:hi_d].min()), EARLIER_FLOORS * floor)
    h, r = REALIGN_HALF, REALIGN_REACH
    j = max(lo_d, h + r + 2) - 1
    for _ in range(REALIGN_TRIES):
        # the next spike into which the acceleration falls, as D is found
        j = kernels.first_spike(mean, z, j + 1, k - 1, need)
        if j < 0:
            break
        tmpl = mean[j - h:j + h + 1] - mean[j - h:j + h + 1].mean()
        shifts = _best_shifts(x, tmpl, j - h, r)
        m2 = _shifted_mean(x, shifts, r)
        z2 = correlate1d(m2, kern, mode='constant')
        k2 = _first_impact(m2, z2, lo_d, hi_d, fraction, floor)
        if abs(k2 - j) > 1 or float(z2[k2]) > float(z2[lo_d:hi_d].min()):
            continue
        n2 = None
        if nulls is not None:
            null_shifts = _best_shifts(nulls, tmpl, j - h, r)
            depth = float(-_shifted_mean(nulls, null_shifts, r)[j - h:j + h + 1].min())
            if float(-m2[k2]) < null_factor * max(depth, 0.0):
                continue
            n2 = _shifted(nulls, null_shifts)
        return _shifted(x, shifts), n2
    return None


@functools.lru_cache(maxsize=4)
def _bootstrap_counts(n: int, bootstrap: int, seed: int) -> npt.NDArray[np.float64]:
    """
    Give each resample's counts of ``n`` draws with replacement from ``n`` passages.

    A multinomial of ``n`` equal cells per resample (numpy's multinomial draw took 7 ms
    for 100 resamples of 1000 passages, this 1.5 ms), as floats for the product with the
    passages; the same for the same arguments, so kept (a full window times its ensemble
    with the same ``n`` every time).

    :param n: passages [1].
    :param bootstrap: resamples [1].
    :param seed: seed of the resampling.
    :returns: read-only array ``(bootstrap, n)`` [1].
    """
    rng = np.random.default_rng(seed)
    draws = rng.integers(0, n, size=(bootstrap, n)) + n * np.arange(bootstrap)[:, None]
    counts = np.bincount(draws.ravel(), minlength=bootstrap * n).reshape(bootstrap, n)
    counts = counts.astype(np.float64)
    counts.flags.writeable = False
    return counts


def time_ensemble(segs: npt.ArrayLike, pre: int, fs: float,
                  timer: Callable[..., tuple], window: tuple[float, float],
                  spike: npt.ArrayLike, impact_fraction: float,
                  settings: EnsembleSettings | None = None, noise: float = 0.0,
                  scores: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
                  search: int = 0, nulls: npt.ArrayLike | None = None,
                  seed: int = 0, rows_timer: Callable[..., tuple] | None = None
                  ) -> EnsembleTiming:
    """
    Time A and D on the average of aligned passages, with a bootstrap over them.

    Passages the tracker aligned on an impact after D are first realigned on D where
    the average shows it (see :func:`_realigned`).

    :param segs: passages ``(count, samples)``, each with its impact at column ``pre``
        [m/s^2].
    :param pre: column of the alignment [samples].
    :param fs: sample rate [Hz].
    :param timer: ``timer(y, i_d, t_min, t_max)`` returning the detector's
        ``(t_d, v_d, ratio, t_a, v_a, where, top)`` (positions in samples of ``y``).
    :param spike: the detector's spike filter (odd length): D is the first spike of the
        average at least ``impact_fraction`` of its deepest deep.
    :param impact_fraction: see ``spike`` [1].
    :param window: possible A-to-D times ``(min, max)`` [s].
    :param settings: tuning (bootstrap count, tests).
    :param noise: robust noise std of the stream the passages come from [m/s^2] (0: the
        impact's depth is not tested).
    :param scores: the passages' ``(score, null)`` (:meth:`ImpactTracker.scores`); None:
        the alignment is not tested.
    :param search: samples of the tracker's search window per impact (0: the matched
        filter's signal-to-noise ratio is not tested).
    :param nulls: the passages' counterparts without an impact
        (:meth:`ImpactTracker.null_passages`); None: the impact is not tested against the
        spike that aligning noise makes.
    :param seed: seed of the resampling.
    :param rows_timer: ``rows_timer(rows, zrows, lo, hi, fraction, floor, t_min, t_max)``
        returning ``(t_d, t_a)`` of each row, the first impact in ``lo .. hi`` timed as
        ``timer`` times it (the detector's ``time_first_impacts``: the resamples in one
        compiled loop, the same results); None: ``timer`` row by row.
    :returns: the timing.
    """
    s = settings or EnsembleSettings()
    x = np.asarray(segs, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ValueError('time_ensemble needs a non-empty (count, samples) array')
    n = x.shape[0]
    counts = _bootstrap_counts(n, s.bootstrap, seed)
    kern = np.asarray(spike, dtype=np.float64)
    lo_d, hi_d = pre - int(math.ceil(BOUNCE_SECONDS * fs)) - 8, pre + 4

    def first(x: npt.NDArray[np.float64]) -> tuple:
        # D: the first impact near the alignment (which the matched filter puts on the
        # passage's best match, often a deeper bounce), deeper than five of the average's
        # noise stds (the bootstrap's spread of its spike-filtered samples)
        mean = x.mean(axis=0)
        boot = counts @ x / n
        z = correlate1d(mean, kern, mode='constant')
        zb = correlate1d(boot, kern, axis=1, mode='constant')
        floor = 5.0 * float(np.median(np.std(zb, axis=0)))
        return mean, boot, z, zb, floor, _first_impact(mean, z, lo_d, hi_d, impact_fraction,
                                                       floor)

    mean, boot, z, zb, floor, k = first(x)
    if nulls is not None:
        nulls = np.asarray(nulls, dtype=np.float64)
        if not (nulls.ndim == 2 and nulls.shape[0] and nulls.shape[1] == x.shape[1]):
            nulls = None     # none, or not the passages' counterparts: the test is skipped
    # where the tracker aligned the passages on an impact after D: realigned on D
    moved = _realigned(x, mean, z, k, nulls, (lo_d, hi_d), floor, kern, impact_fraction,
                       s.null_factor)
    if moved is not None:
        x, nulls = moved
        mean, boot, z, zb, floor, k = first(x)
    t_d, v_d, sharpness, t_a, v_a, where, top = timer(mean, k, *window)
    j = int(round(t_a))
    smb = _smoothed(boot)
    spread = float(np.std(smb[:, j]))
    snr = float(top / spread) if spread > 0 else math.inf
    # A of the average: the maximum of a quartic fitted to its top half (where that is
    # at least seven samples wide; the detector's sub-sample maximum otherwise): a broad
    # de-stress is timed by its whole top, not by the one sample the noise raises most
    sm = _smoothed(mean[None, :])[0]
    span = _top(sm, j, TOP_LEVEL)
    fit = span[1] - span[0] >= 7 and s.fit_top
    if fit:
        t_a = float(_vertices(sm[None, :], np.array([j]), span[0] - j, span[1] - j)[0])
    if rows_timer is not None:
        bd, ba = rows_timer(boot, zb, lo_d, hi_d, impact_fraction, floor, *window)
    else:
        bd = np.empty(s.bootstrap)
        ba = np.empty(s.bootstrap)
        for b in range(s.bootstrap):
            kb = _first_impact(boot[b], zb[b], lo_d, hi_d, impact_fraction, floor)
            bd[b], _, _, ba[b], _, _, _ = timer(boot[b], kb, *window)
    if fit:
        ba = _vertices(smb, np.round(ba).astype(np.int64), span[0] - j, span[1] - j)
    tb = (bd - ba) / fs
    tti = (t_d - t_a) / fs
    share = math.nan
    if scores is not None:
        score, null = (np.asarray(v, dtype=np.float64) for v in scores)
        share = float(np.mean(score > np.quantile(null, s.null_quantile))) \
            if score.size and null.size else 0.0
    aligned = scores is None or share >= s.min_aligned
    mf_snr = math.nan
    if noise > 0:
        c = mean - mean.mean()
        mf_snr = math.sqrt(max(float(c @ c) - c.size * noise ** 2 / n, 0.0)) / noise
    if search > 1 and noise > 0:
        aligned = aligned and mf_snr >= math.sqrt(2.0 * math.log(search)) + s.mf_margin
    # the alignment is tested on the event the passages were aligned on: D itself, or,
    # where D lies beyond the spike filter's reach before it, the later event the tracker
    # locked onto (a bounce, stronger than the first impact under a heavy ring at a low
    # speed: 2 mm, 110 kg, 10 rps). D's own depth against the aligned null's compared a
    # first impact with a bounce's alignment (such streams were withheld with A-to-D
    # right to 0.3%); D is then tested by the bootstrap (its floor and spread)
    depth = float(-mean[k])
    if k < pre - kern.size // 2:
        depth = max(depth, float(-mean[pre - 3:pre + 4].min()))
    null_depth = math.nan
    if nulls is not None:
        null_depth = float(-nulls.mean(axis=0)[pre - 3:pre + 4].min())
        aligned = aligned and depth >= s.null_factor * max(null_depth, 0.0)
    resolved = (n >= s.min_passages and where == 0 and snr >= s.destress_snr and tti > 0
                and float(np.std(tb)) <= s.max_spread * tti and depth >= s.min_snr * noise
                and aligned)
    return EnsembleTiming(n, float(tti), tb, snr, float(-mean[k]), int(where), bool(resolved),
                          share, mf_snr, null_depth, float(sharpness))


def _smooth_length(n: int) -> int:
    """Return the largest length up to ``n`` with no prime factor above 5 [samples]."""
    best = 1
    p2 = 1
    while p2 <= n:
        p3 = p2
        while p3 <= n:
            p5 = p3
            while p5 <= n:
                best = max(best, p5)
                p5 *= 5
            p3 *= 3
        p2 *= 2
    return best


class BallPassLine:
    """
    The outer race's ball-pass line in the squared envelope: impacts repeat or not.

    The classic test of bearing diagnostics: impacts once a ball-pass period put a line
    at the ball-pass frequency into the spectrum of the signal's squared envelope, whether
    or not single impacts stand out of the noise. The squared high-passed signal is
    averaged down to about ``rate`` and its last ``seconds`` kept (cut to a length whose FFT
    is quick: 9.7 s of 10 at 4267 Hz); :meth:`line_db` gives
    the spectrum's highest value near the ball-pass frequency (7% below it to 3% above:
    the cage slips back) over the median of the band around it.

    :param sample_rate: rate of the samples it is given [Hz].
    :param rate: rate of the kept envelope [Hz] (rounded to a whole decimation).
    :param seconds: envelope kept [s].
    """

    def __init__(self, sample_rate: float, rate: float = 4096.0, seconds: float = 10.0
                 ) -> None:
        self._down = max(int(round(sample_rate / rate)), 1)
        self.rate = sample_rate / self._down
        # the kept length is the longest with prime factors 2, 3 and 5 alone: its FFT
        # costs 0.7 ms where 10 s at 4267 Hz (2 x 3 x 13 x 547) took 10 ms
        self._keep = _smooth_length(int(seconds * self.rate))
        self.reset()

    def reset(self) -> None:
        """Forget the envelope."""
        self._env = np.zeros(0)
        self._rest = np.zeros(0)
        self._total = 0                          # envelope samples made so far
        self._spec: tuple = (-1, None, None)     # (at _total, spectrum, frequencies)

    @property
    def seconds(self) -> float:
        """Envelope kept now [s]."""
        return self._env.size / self.rate

    def process(self, y: npt.NDArray[np.float64]) -> None:
        """
        Consume high-passed samples.

        :param y: acceleration [m/s^2], consecutive with the previous ones.
        """
        x = np.concatenate([self._rest, np.asarray(y, dtype=np.float64) ** 2])
        whole = x.size // self._down * self._down
        self._rest = x[whole:]
        if whole:
            self._env = np.concatenate([self._env, x[:whole].reshape(-1, self._down)
                                        .mean(axis=1)])[-self._keep:]
            self._total += whole // self._down

    @property
    def full(self) -> bool:
        """Whether the kept envelope spans its whole ``seconds`` [bool]."""
        return self._env.size >= self._keep

    def _spectrum(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Amplitude spectrum of the kept envelope [m^2/s^4] and its frequencies [Hz]."""
        n = self._env.size
        if self._spec[0] != self._total:
            window = hann(n)
            spec = np.abs(np.fft.rfft((self._env - self._env.mean()) * window)) / \
                (0.5 * window.sum())
            self._spec = (self._total, spec, np.fft.rfftfreq(n, 1.0 / self.rate))
        return self._spec[1], self._spec[2]

    def line_amplitude(self, ball_pass_hz: float) -> float:
        """
        Size of the ball-pass component [m/s^2]; NaN with under 2 s of envelope.

        The square root of the squared envelope's largest amplitude within -7%/+3% of the
        ball-pass frequency: a coherent line, so noise does not raise it as it lowers the
        line's prominence (:meth:`line_db`). Impacts and de-stresses of a spall give a
        few percent of F_c / m_o and more; a healthy bearing's varying compliance under
        0.2% (BENCHMARKS.md).

        :param ball_pass_hz: the outer race's ball-pass frequency at the speed [Hz].
        :returns: the amplitude's square root.
        """
        if self._env.size < 2.0 * self.rate or not 0.0 < 1.03 * ball_pass_hz < 0.5 * self.rate:
            return math.nan
        spec, f = self._spectrum()
        band = (f >= 0.93 * ball_pass_hz) & (f <= 1.03 * ball_pass_hz)
        return math.sqrt(float(spec[band].max())) if band.any() else math.nan

    def line_db(self, ball_pass_hz: float) -> float:
        """
        Prominence of the ball-pass line [dB]; NaN with under 2 s of envelope.

        :param ball_pass_hz: the outer race's ball-pass frequency at the speed [Hz].
        :returns: ``10 log10`` of the peak near it over the median of
            ``0.5-1.5`` times it (without the peak's own band).
        """
        n = self._env.size
        if n < 2.0 * self.rate or not 0.0 < 1.5 * ball_pass_hz < 0.5 * self.rate:
            return math.nan
        spec, f = self._spectrum()
        spec = spec ** 2
        band = (f >= 0.93 * ball_pass_hz) & (f <= 1.03 * ball_pass_hz)
        around = (f >= 0.5 * ball_pass_hz) & (f <= 1.5 * ball_pass_hz) & ~band
        if not band.any() or around.sum() < 8:
            return math.nan
        ref = float(np.median(spec[around]))
        return 10.0 * math.log10(max(float(spec[band].max()), 1e-300) / max(ref, 1e-300))
