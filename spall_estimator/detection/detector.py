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
Streaming detector of the de-stress (A) and impact (D) events.

For every ball passage the outer ring first accelerates upwards as the ball
unloads it (A, the de-stress maximum) and then, a time-to-impact later, is
struck downwards by the ball's impact on the trailing edge (D, the impact's
extreme); see Fig. 12 of the paper. The detector

1. removes the slow part of the signal (offset, ring modes below ``highpass_hz``)
   with a linear-phase high-pass (the signal minus three cascaded moving averages)
   whose delay is compensated;
2. measures the noise robustly (median absolute deviation) on fixed blocks of
   the stream;
3. takes as D the first strong negative spike of each passage (the signal minus
   its smoothed copy) that the acceleration falls into (later bounces within half
   a ball-pass period belong to the same passage);
4. looks for A only inside the physically possible window before D, from the
   widest time-to-impact the spall floor allows (Eq. 45-46) to the narrowest
   spall that disconnects (Eq. 14), as the largest maximum of a lightly
   smoothed copy; a sharp spike within ``kernels.BEFORE_A_SECONDS`` before that A, with a
   clear de-stress before it, is the first impact (A was its overshoot, D a bounce) and
   becomes D;
5. times both to a fraction of a sample by band-limited (windowed-sinc)
   interpolation, and rejects a passage without clear events; a spike that is
   not sharp (an impact lasts less than a sample) and follows A closely is the
   corner of a ball's re-loading, not an impact: the passage is unresolvable,
   its spall at the lower bound (:data:`UNRESOLVED`).

It depends on the physics of Fig. 12 only, not on a particular simulator, and
gives the same events whatever the frame sizes (state is carried between
frames; all decisions are on absolute sample indices).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
import functools
import math
import statistics
from typing import Callable, NamedTuple

import numpy as np
import numpy.typing as npt

from spall_estimator.detection import kernels


#: reason of a rejection where the de-stress runs into the impact: the flight is shorter
#: than the sampling resolves, the spall is at its lower bound
MERGED = 'A and D merge: the flight is too short to resolve (spall at the lower bound)'
#: reason of a rejection where the impact candidate is not a sharp spike but the corner of
#: the broad re-loading pulse: the ball does not fly, or its impact is hidden in the fall
#: from A (spall at the lower bound)
NOT_SHARP = ('no sharp impact: the ball does not leave the raceways, or its flight is too '
             'short to resolve (spall at the lower bound)')
#: rejections that say the flight is unresolvable rather than that the signal is unclear
UNRESOLVED = (MERGED, NOT_SHARP)
#: an earlier spike between A and the impact candidate is the first impact (the candidate
#: a deeper bounce behind it) when it is at least this share of the candidate's depth [1]:
#: the flight before a first impact stays under 0.38 of it (general model, 0.75-4.5 mm),
#: while the bounce 60-500 us later is often 1.3-2.2 times as deep, so in noise the first
#: impact can miss the detection threshold that its bounce passes
FIRST_IMPACT_SHARE = 0.45
#: expected number of noise samples, per passage, deep enough to be taken for that
#: earlier impact: sets its threshold in noise stds from the length of the flight [1]
FIRST_IMPACT_FALSE = 0.02
#: reason of a rejection where nothing rises above the noise before the impact candidate
NO_DESTRESS = 'no de-stress above the noise before the impact'
#: reason of a rejection where a weak de-stress is followed by no sharp impact
NO_IMPACT = 'no sharp impact after a weak de-stress'
#: reason of a rejection where the record does not yet hold the candidate's A window
NO_ROOM = 'not enough signal before the impact'
#: reason of a rejection where the de-stress maximum is the first sample of its window
EDGE = 'the de-stress maximum lies on the edge of the window'
#: reason of a rejection where A, timed sub-sample, does not come before D
A_AFTER_D = 'A does not precede D'
#: the rejection reason of each outcome code of :func:`kernels.scan_passages`
_REASONS = {kernels.NO_ROOM: NO_ROOM, kernels.NO_DESTRESS: NO_DESTRESS,
            kernels.NOT_SHARP: NOT_SHARP, kernels.NO_IMPACT: NO_IMPACT,
            kernels.MERGED: MERGED, kernels.EDGE: EDGE, kernels.A_AFTER_D: A_AFTER_D}


class Passage(NamedTuple):
    """
    One ball passage found in the stream (a named tuple: a stream makes thousands).

    :param t_a: time of A, the de-stress maximum [s] (stream time).
    :param t_d: time of D, the impact's extreme [s].
    :param peak_a: acceleration at A, after the high-pass [m/s^2].
    :param peak_d: acceleration at D, after the high-pass [m/s^2].
    :param noise: robust noise level at the time [m/s^2].
    :param shaft_hz: shaft speed used [Hz].
    :param sharpness: depth of the impact's spike through the narrow filter over that
        through the wide one [1] (see ``DetectorSettings.impact_sharpness``).
    """

    t_a: float
    t_d: float
    peak_a: float
    peak_d: float
    noise: float
    shaft_hz: float
    sharpness: float = math.nan

    @property
    def tti_ad(self) -> float:
        """``t_D - t_A`` [s]."""
        return self.t_d - self.t_a


@dataclass(frozen=True)
class Rejection:
    """
    A passage whose events were not clear enough to use.

    :param t: time of its impact candidate [s].
    :param reason: why it was rejected.
    """

    t: float
    reason: str


@dataclass(frozen=True)
class DetectorSettings:
    """
    Tuning of the detector; the defaults suit any signal with the physics of Fig. 12.

    :param highpass_hz: cut-off of the baseline-removing high-pass [Hz].
    :param impact_sigma: impact threshold in noise standard deviations [1].
    :param destress_sigma: de-stress threshold in noise standard deviations [1].
    :param impact_fraction: impact threshold as a fraction of the recent impacts'
        median depth [1], so ringing after an impact is not taken for one; also the least
        depth of a first impact before the deepest spike of a flight, as a fraction of it.
    :param impact_fraction_low_rate: the same for a stream sampled at 25.6 kHz or less
        [1] (between 25.6 and 51.2 kHz interpolated in the logarithm of the rate;
        :func:`impact_fraction_at`): the DAQ's anti-aliasing filter takes the depth off a
        spike as short as an impact, not off the slow wiggles of a ball's flight.
    :param noise_block: samples per block of the noise estimate [1].
    :param smooth_samples: std of the Gaussian smoothing used to find A [samples].
    :param impact_smooth: std of the smoothing (near-Gaussian: three running means) whose
        smoothed copy is subtracted to isolate the impacts' sharp spikes from broad
        pulses (de-stress, re-loading) [samples].
    :param destress_clear_sigma: a de-stress this many noise standard deviations high
        marks a spall even where its impact cannot be resolved [1].
    :param sharp_smooth: std of the narrower Gaussian of the sharpness test [samples].
    :param impact_sharpness: least ratio of the spike depth at ``sharp_smooth`` to that at
        ``impact_smooth`` [1]. An impact lasts less than a sample, so its spike is the
        sensor's impulse response: the ratio is 0.8-1.0 for a sensor flat to 10 kHz or
        more, 0.72 with a resonance at 8 kHz and 0.60 at 6 kHz, while the corner of a
        broad pulse (the re-loading of a ball that did not fly) gives 0.4-0.67.
    """

    highpass_hz: float = 400.0
    impact_sigma: float = 5.0
    destress_sigma: float = 2.5
    impact_fraction: float = 0.35
    impact_fraction_low_rate: float = 0.5
    noise_block: int = 4096
    smooth_samples: float = 1.0
    impact_smooth: float = 2.5
    destress_clear_sigma: float = 6.0
    sharp_smooth: float = 1.5
    impact_sharpness: float = 0.7


def impact_fraction_at(settings: DetectorSettings, sample_rate: float) -> float:
    """
    Give the impact fraction for a stream sampled at ``sample_rate`` [Hz].

    ``impact_fraction`` from 51.2 kHz up, ``impact_fraction_low_rate`` at 25.6 kHz and
    below, log-linear between. At 25.6 kHz a 1 mm spall's first-impact look-back took a
    wiggle of the flight, 110 us after A, for the impact (28% low) at 0.35; at 0.5 it is
    0.7% off, while 0.65 took a 4.5 mm spall's bounce (BENCHMARKS.md).

    :param settings: the detector's tuning.
    :param sample_rate: the stream's own rate, before the estimator resamples it [Hz].
    :returns: the fraction [1].
    """
    hi, lo = settings.impact_fraction, settings.impact_fraction_low_rate
    x = math.log2(max(min(sample_rate, 51200.0), 25600.0) / 25600.0)   # 0 .. 1
    return lo + (hi - lo) * x


def _lanczos_matrix(a: int, oversample: int) -> npt.NDArray[np.float64]:
    """Weights that map samples i-a .. i+a+1 to the values on a grid from i-1 to i+1."""
    grid = np.linspace(-1.0, 1.0, 2 * oversample + 1)
    taps = np.arange(-a, a + 2)
    d = grid[:, None] - taps[None, :]
    w = np.sinc(d) * np.sinc(d / a)
    w[np.abs(d) >= a] = 0.0
    return w


#: ``u`` where ``sinc(u) ** 3 = 1/2``: three moving averages of ``L`` samples have half gain
#: at ``u fs / L``
_BOX_HALF_GAIN = 0.3659


def _spike_kernel(sigma: float, radius: int) -> npt.NDArray[np.float64]:
    """Identity minus a unit-sum Gaussian of std ``sigma`` [samples], ``2 radius + 1`` taps."""
    k = np.arange(-radius, radius + 1)
    g = np.exp(-0.5 * (k / sigma) ** 2)
    out = -g / g.sum()
    out[radius] += 1.0
    return out


def median(x: npt.NDArray[np.float64]) -> float:
    """Median by partition (the upper middle for an even count): no sort, no copies kept."""
    k = x.size // 2
    return float(np.partition(x, k)[k])


def mad(x: npt.NDArray[np.float64]) -> float:
    """Median absolute deviation from the median."""
    return median(np.abs(x - median(x)))


@functools.lru_cache(maxsize=8)
def hann(n: int) -> npt.NDArray[np.float64]:
    """
    Give the Hann window of ``n`` samples (``np.hanning``), computed once a length.

    Read-only: the equaliser and the ball-pass line take windows of a few fixed lengths
    every fit (41472 samples: 1.3 ms each time).
    """
    w = np.hanning(n)
    w.flags.writeable = False
    return w


def flight_ring(shapes: list[npt.NDArray[np.float64]], fs: float, tti: float,
                after_a: float = 160e-6, before_d: float = 40e-6) -> float:
    """
    Measure how deep the average flight dips before its impact, as a share of the impact.

    The passages' spike-filtered signals are averaged aligned on D (noise falls as the
    square root of their number); within the flight (from ``after_a`` after A, at the
    median A-to-D time ``tti``, to ``before_d`` before D) a ball in the air leaves the
    ring quiet: the general model's flights stay under a fifth of the impact. A dip there
    is a ring the equaliser left, whose later cycle the passages took for D (a 5 kHz
    mount only partly undone in noise read 17-22% wide: D one or two cycles late).

    :param shapes: per passage, the spike-filtered signal up to D, D last [m/s^2]
        (empty ones are skipped; the others are cut to the shortest).
    :param fs: their sample rate [Hz].
    :param tti: median A-to-D time [s].
    :param after_a: start of the flight searched, after A [s].
    :param before_d: end of the flight searched, before D [s].
    :returns: the deepest dip of the average in the flight over the average's depth at
        D [1]; NaN with fewer than six shapes or no flight left to search.
    """
    rows = [np.asarray(v, dtype=np.float64) for v in shapes if len(v)]
    if len(rows) < 6 or not tti > 0.0:
        return math.nan
    n = min(v.size for v in rows)
    avg = np.mean([v[v.size - n:] for v in rows], axis=0)
    depth = -float(avg[-1])
    first = n - 1 - int(round((tti - after_a) * fs))
    last = n - 1 - int(round(before_d * fs))
    first = max(first, 0)
    if depth <= 0.0 or last <= first:
        return math.nan
    return max(-float(avg[first:last].min()), 0.0) / depth


@functools.lru_cache(maxsize=16)
def _sigma_table(n: int) -> npt.NDArray[np.float64]:
    """
    Give the depths [noise stds] noise reaches in ``0 .. n - 1`` samples.

    Each with :data:`FIRST_IMPACT_FALSE` expected false spikes; inf for no samples.
    """
    normal = statistics.NormalDist()
    return np.array([math.inf] + [normal.inv_cdf(1.0 - FIRST_IMPACT_FALSE / k)
                                  for k in range(1, n)])


_LANCZOS_A = 6
_LANCZOS_OVERSAMPLE = 32
_LANCZOS = _lanczos_matrix(_LANCZOS_A, _LANCZOS_OVERSAMPLE)
#: samples kept on each side of the A window for the interpolation around the maximum
_A_MARGIN = 8


class EventDetector:
    """
    Find A and D of every ball passage in a stream of frames.

    :param sample_rate: [Hz].
    :param tti_window: function of the shaft speed [Hz] returning the physically possible
        A-to-D times ``(min, max)`` [s].
    :param ball_pass_hz: function of the shaft speed [Hz] returning the ball-pass
        frequency of the outer race [Hz].
    :param corner_tti: function of the shaft speed [Hz] returning the longest A-to-D time
        [s] at which a spike that is not sharp is taken for the corner of a re-loading
        (a ball that did not fly) rather than for an impact through a resonant sensor;
        None: at any time.
    :param settings: tuning.
    """

    def __init__(self, sample_rate: float, tti_window: Callable[[float], tuple[float, float]],
                 ball_pass_hz: Callable[[float], float],
                 settings: DetectorSettings | None = None,
                 corner_tti: Callable[[float], float] | None = None) -> None:
        if not (sample_rate > 0.0 and math.isfinite(sample_rate)):
            raise ValueError(f'sample rate must be a positive number of Hz, got {sample_rate!r}')
        self.fs = float(sample_rate)
        self.settings = settings or DetectorSettings()
        self.tti_window = tti_window
        self.ball_pass_hz = ball_pass_hz
        self.corner_tti = corner_tti
        s = self.settings
        # the baseline: three cascaded moving averages (a quadratic B-spline, linear phase,
        # sidelobes below -40 dB) whose gain is one half at highpass_hz; the high-pass is
        # the signal minus it (kernels.highpass). Running sums make it cost the same at
        # any cut-off
        self._box = max(int(round(_BOX_HALF_GAIN * self.fs / s.highpass_hz)) | 1, 3)
        self._hp_taps = 3 * (self._box - 1) + 1
        self._delay = (self._hp_taps - 1) // 2
        radius = int(math.ceil(4 * s.smooth_samples))
        k = np.arange(-radius, radius + 1)
        self._smooth = np.exp(-0.5 * (k / s.smooth_samples) ** 2)
        self._smooth /= self._smooth.sum()
        self._smooth_r = radius
        # spike filter: identity minus a near-Gaussian low-pass (symmetric: no timing
        # shift), three running means of L samples (a quadratic B-spline of std
        # sqrt((L^2 - 1) / 4), the nearest to impact_smooth): three additions a sample
        self._spike_len = max(int(round(math.sqrt(4.0 * s.impact_smooth ** 2 + 1.0))) | 1, 3)
        self._spike_r = 3 * (self._spike_len - 1) // 2
        self._sharp = _spike_kernel(s.sharp_smooth, int(math.ceil(4 * s.sharp_smooth)))
        box = np.ones(self._spike_len) / self._spike_len
        self.spike_kernel = -np.convolve(np.convolve(box, box), box)
        self.spike_kernel[self._spike_r] += 1.0
        self.reset()

    def reset(self) -> None:
        """Forget the stream (a restart, a gap): start again at the next sample."""
        self._raw = np.zeros(0)          # raw samples from index _raw0
        self._raw0 = 0
        self._y = np.zeros(0)            # high-passed samples from index _y0
        self._z = np.zeros(0)            # their spike-filtered copy, on the same indices
        self._y0 = None
        self._n_in = 0                   # samples received since the reset
        self._t_origin = None            # stream time of index 0
        self._done = 0                   # D candidates examined up to this index
        self._last_d = -10 ** 12         # index of the last accepted impact cluster
        self._noise: float | None = None
        self._noise_z = 0.0
        self._depth_ref = 0.0
        self._destress_snr = 0.0
        self._blocks: deque[tuple[int, float, float, float]] = deque(maxlen=256)
        self._noise_next = 0              # end index of the next noise block (set below)
        self._depths: list[float] = []
        self._depth_median = 0.0
        self._shaft_hz = math.nan
        self._fresh: tuple[int, npt.NDArray[np.float64]] = (0, np.zeros(0))
        self._shapes: list[npt.NDArray[np.float64]] = []

    @property
    def time_origin(self) -> float | None:
        """Stream time of sample index 0 [s], None before the first frame."""
        return self._t_origin

    @property
    def shapes(self) -> list[npt.NDArray[np.float64]]:
        """
        Give the spike-filtered signal before each passage the last frame found.

        One array per passage, in order: the samples from the longest A-to-D time
        searched before D up to D itself (the last sample) [m/s^2]; empty where the
        record did not reach back so far (the stream's first passage).
        """
        return self._shapes

    @property
    def fresh(self) -> tuple[int, npt.NDArray[np.float64]]:
        """Give the samples the last frame completed through the high-pass: (index, samples)."""
        return self._fresh

    def time_events(self, y: npt.NDArray[np.float64], i_d: int, t_min: float, t_max: float
                    ) -> tuple[float, float, float, float, float, int, float]:
        """
        Time D near sample ``i_d`` and A before it on a high-passed record, as for a passage.

        :param y: high-passed acceleration [m/s^2], with room for the filters around the
            A window and D.
        :param i_d: sample of the impact.
        :param t_min: shortest A-to-D time searched [s].
        :param t_max: longest A-to-D time searched [s].
        :returns: ``(t_d, v_d, sharpness, t_a, v_a, where, top)``: positions in samples of
            ``y``, depths and heights [m/s^2], sharpness [1], where A lies (0 inside its
            window, 1 at its start, 2 at its end) and the smoothed height at A [m/s^2].
        """
        y = np.ascontiguousarray(y, dtype=np.float64)
        r = self._spike_r
        z = np.zeros_like(y)
        z[r:y.size - r] = kernels.highpass(y, self._spike_len)
        return self._events(y, z, i_d, t_min, t_max)

    def time_first_impacts(self, rows: npt.NDArray[np.float64], zrows: npt.NDArray[np.float64],
                           lo: int, hi: int, fraction: float, floor: float, t_min: float,
                           t_max: float) -> tuple[npt.NDArray[np.float64],
                                                  npt.NDArray[np.float64]]:
        """
        Time the first impact D and A before it on every row, in one compiled loop.

        D is the first spike of ``zrows`` within ``lo .. hi`` at least ``fraction`` of the
        deepest there and ``floor`` deep (else the deepest); then each row is timed as
        :meth:`time_events` times it.

        :param rows: high-passed records ``(count, samples)`` [m/s^2].
        :param zrows: their spike-filtered copies (:attr:`spike_kernel`) [m/s^2].
        :param lo: first sample where D may lie.
        :param hi: one past the last.
        :param fraction: least depth of D as a share of the deepest spike there [1].
        :param floor: least depth of D [m/s^2].
        :param t_min: shortest A-to-D time searched [s].
        :param t_max: longest A-to-D time searched [s].
        :returns: ``(t_d, t_a)`` of each row, positions in samples.
        """
        return kernels.first_impacts_and_destress(
            np.ascontiguousarray(rows, dtype=np.float64),
            np.ascontiguousarray(zrows, dtype=np.float64), int(lo), int(hi), float(fraction),
            float(floor), self._spike_len, *self._a_offsets(t_min, t_max), self._sharp,
            self._smooth, _LANCZOS, _LANCZOS_OVERSAMPLE, _A_MARGIN)

    def _a_offsets(self, t_min: float, t_max: float) -> tuple[int, int]:
        """Give the samples from an impact back to the first and the last where A may lie."""
        return int(math.ceil(t_max * self.fs)) + 2, max(int(math.floor(t_min * self.fs)), 1)

    def _a_window(self, i_d: int, t_min: float, t_max: float) -> tuple[int, int]:
        """First and last sample where A may lie before an impact at ``i_d``."""
        off_lo, off_hi = self._a_offsets(t_min, t_max)
        return i_d - off_lo, i_d - off_hi

    def _events(self, y: npt.NDArray[np.float64], z: npt.NDArray[np.float64], i_d: int,
                t_min: float, t_max: float
                ) -> tuple[float, float, float, float, float, int, float]:
        """Time D and A on ``y`` and its spike-filtered ``z`` (see :meth:`time_events`)."""
        lo, hi = self._a_window(i_d, t_min, t_max)
        pd, vd, narrow, pa, va, where, top = kernels.impact_and_destress(
            y, z, i_d, lo, hi, self._sharp, self._smooth, _LANCZOS, _LANCZOS_OVERSAMPLE,
            _A_MARGIN)
        # sharpness: the spike seen through the narrower filter, at the sample nearest D
        ratio = narrow / min(z[int(round(pd))], -1e-300)
        return pd, vd, ratio, pa, va, where, top

    @property
    def noise(self) -> float | None:
        """Robust noise level of the latest complete block [m/s^2], or None while warming up."""
        return self._noise

    @property
    def destress_snr(self) -> float:
        """
        Typical de-stress of the latest block, in noise standard deviations [1].

        The median over the block's ball-pass periods of each period's highest sample of
        the high-passed signal: about 3 for noise alone, well above it when balls unload
        the ring once a period, whether or not they then fly and strike.
        """
        return self._destress_snr

    def process(self, samples: npt.ArrayLike, t0: float, shaft_hz: float
                ) -> tuple[list[Passage], list[Rejection]]:
        """
        Consume one frame.

        :param samples: acceleration [m/s^2], consecutive with the previous frame.
        :param t0: stream time of the first sample [s]; only the first frame after a
            reset sets the time origin, later frames are placed by sample count.
        :param shaft_hz: shaft speed during the frame [Hz].
        :returns: the passages and rejections completed by this frame.
        """
        x = np.asarray(samples, dtype=np.float64)
        self._fresh = (0, np.zeros(0))
        self._shapes = []
        if self._t_origin is None:
            self._t_origin = float(t0)
        self._shaft_hz = float(shaft_hz)
        self._raw = np.concatenate([self._raw, x])
        self._n_in += x.size
        self._filter()
        self._update_noise()
        return self._scan()

    # ------------------------------------------------------------------ stages
    def _filter(self) -> None:
        n = self._hp_taps
        if len(self._raw) < n:
            return
        out = kernels.highpass(self._raw, self._box)
        first = self._raw0 + self._delay  # index of out[0]
        if self._y0 is None:
            self._y0 = first
            self._noise_next = first + self.settings.noise_block
        self._fresh = (first, out)
        self._y = np.concatenate([self._y, out])
        # the spike filter, once per sample, where its whole support has arrived
        r = self._spike_r
        have, want = len(self._z), len(self._y) - r
        first_z = max(have, r)
        if want > first_z:
            new = kernels.highpass(self._y[first_z - r:want + r], self._spike_len)
            self._z = np.concatenate([self._z, np.zeros(first_z - have), new])
        keep = n - 1
        self._raw0 += len(self._raw) - keep
        self._raw = self._raw[-keep:]

    def _update_noise(self) -> None:
        block = self.settings.noise_block
        if self._y0 is None:
            return
        end = self._y0 + len(self._z)
        while end >= self._noise_next and self._noise_next - block >= self._y0:
            seg = self._y[self._noise_next - block - self._y0:self._noise_next - self._y0]
            # (every second sample is plenty for a robust noise level and halves the cost)
            self._noise = 1.4826 * mad(seg[::2])
            zseg = self._z[self._noise_next - block - self._y0:self._noise_next - self._y0]
            self._noise_z = 1.4826 * mad(zseg[::2])
            # the typical impact depth: the median over ball-pass periods of each period's
            # deepest sample (noise-level for a healthy bearing)
            if self._shaft_hz > 0.0:
                period = max(int(self.fs / self.ball_pass_hz(self._shaft_hz)), 1)
                whole = zseg[:len(zseg) // period * period]
                if whole.size:
                    self._depth_ref = median(-whole.reshape(-1, period).min(axis=1))
                    # and the typical de-stress: each period's highest sample, in noise stds
                    rise = seg[:whole.size].reshape(-1, period).max(axis=1)
                    self._destress_snr = median(rise) / max(self._noise, 1e-12)
            # decisions use the block that ended last before the sample in question, so
            # they do not depend on where the frames were cut
            self._blocks.append((self._noise_next, self._noise, self._noise_z, self._depth_ref))
            self._noise_next += block

    def _scan(self) -> tuple[list[Passage], list[Rejection]]:
        found: list[Passage] = []
        rejected: list[Rejection] = []
        if self._noise is None or self._y0 is None or not self._shaft_hz > 0.0:
            self._trim()
            return found, rejected
        fs = self.fs
        t_min, t_max = self.tti_window(self._shaft_hz)
        period = 1.0 / self.ball_pass_hz(self._shaft_hz)
        sep = int(0.5 * period * fs)
        # look ahead far enough for the spike filter and the sub-sample interpolation
        look = self._spike_r + 2 * _LANCZOS_A + 12
        y = self._y
        y0 = self._y0
        end = y0 + len(y) - look
        start = max(self._done, y0 + 1, y0 + int(t_max * fs) + 16)
        if end <= start:
            self._trim()
            return found, rejected
        r = self._spike_r
        start = max(start, y0 + r + 1, self._blocks[0][0] if self._blocks else end)
        if end <= start:
            self._trim()
            return found, rejected
        # blocks that ended before the one in force at start are not needed again
        while len(self._blocks) > 1 and self._blocks[1][0] <= start:
            self._blocks.popleft()
        z = self._z[start - 1 - y0:end + 1 - y0]  # start-1 .. end
        mid = z[1:-1]
        blocks = list(self._blocks)
        ends = np.array([b[0] for b in blocks])
        sets = self.settings
        # each block's impact threshold (the noise, the typical depth); the recent impacts'
        # depth, which changes as passages are found, is checked one candidate at a time
        floors = np.array([max(sets.impact_sigma * max(b[2], 1e-12),
                               sets.impact_fraction * b[3]) for b in blocks])
        cand = np.flatnonzero((mid < -floors.min()) & (mid <= z[:-2]) & (mid < z[2:]))
        which = np.searchsorted(ends, cand + start, side='right') - 1
        # the impact strikes the ring downwards: its acceleration falls into D (a sharp
        # rise, the onset of a de-stress, is no impact)
        keep = (mid[cand] < -floors[which]) & (y[cand + start - y0] < y[cand + start - 2 - y0])
        picked = cand[keep] + start - y0   # record indices
        blk = which[keep]
        noise = np.array([max(b[1], 1e-12) for b in blocks])[blk]
        noise_z = np.array([b[2] for b in blocks])[blk]
        off_lo, off_hi = self._a_offsets(t_min, t_max)
        corner = math.inf if self.corner_tti is None else float(self.corner_tti(self._shaft_hz))
        depths = np.zeros(32)
        depths[:len(self._depths)] = self._depths
        (_, codes, which_c, pds, vds, ratios, pas, vas, last_d, n_depths,
         self._depth_median) = kernels.scan_passages(
            self._y, self._z, picked.astype(np.int64), noise, noise_z, self._last_d - y0,
            sep, depths, len(self._depths), self._depth_median, sets.impact_fraction, off_lo,
            off_hi, self._smooth_r + _A_MARGIN, self._sharp, self._smooth, _LANCZOS,
            _LANCZOS_OVERSAMPLE, _A_MARGIN, self._spike_len, FIRST_IMPACT_SHARE,
            _sigma_table(off_lo + _A_MARGIN + 8), sets.impact_sharpness, sets.destress_sigma,
            sets.destress_clear_sigma, corner, self._t_origin, float(y0), fs)
        self._last_d = int(last_d) + y0
        self._depths = depths[:n_depths].tolist()
        shaft_hz = self._shaft_hz
        reach = int(t_max * fs) + 2
        t_origin = self._t_origin
        zrec = self._z
        noise_at = noise.tolist()
        # (Python numbers: a stream makes thousands of passages, numpy scalars cost more)
        columns = (codes, pds, pas, vds, vas, ratios, which_c)
        for c, pd, pa, vd, va, ratio, at in zip(*(col.tolist() for col in columns)):
            t_d = t_origin + (y0 + pd) / fs
            if c == kernels.PASSAGE:
                i = int(round(pd))
                self._shapes.append(zrec[i - reach:i + 1].copy() if i >= reach
                                    else np.zeros(0))
                found.append(Passage(t_origin + (y0 + pa) / fs, t_d, va, vd, noise_at[at],
                                     shaft_hz, ratio))
            else:
                rejected.append(Rejection(t_d, _REASONS[c]))
        self._done = end
        self._trim()
        return found, rejected

    def _trim(self) -> None:
        if self._y0 is None or not self._shaft_hz > 0.0:
            return
        keep = int((self.tti_window(self._shaft_hz)[1] + 0.01) * self.fs) + 64
        # the open noise block must stay whole
        keep = max(keep, self._y0 + len(self._y) - (self._noise_next - self.settings.noise_block))
        cut = len(self._y) - keep
        if cut > 0:
            self._y = self._y[cut:]
            self._z = self._z[cut:]
            self._y0 += cut
