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
Blind equalisation of the measurement chain, and resampling to the detector's rate.

A housing or a mount between the outer ring and the accelerometer rings at its own
modes: every impact excites the same lightly damped resonances, and after each impact
the signal is their free decay, which a low-order linear-prediction (AR) model predicts
exactly, its poles the chain's. The equaliser

1. finds the impacts of the last ``fit_seconds`` of the stream (high-passed, so the
   ring's slow motion does not steer it) as the strongest peaks at least
   ``peak_separation`` apart, and fits one AR model by least squares to the decays that
   follow them (``segment_seconds`` each, from three samples after the peak, each
   ending where the next excitation, a bounce or the impact after a de-stress, lifts its
   envelope: the covariance method over many segments, Prony's idea), every
   ``update_seconds`` (so it follows a mount that changes with temperature); fitted to
   the whole stream instead,
   the AR model also models the de-stress pulses and the ring's own motion, and its
   poles came out with two to four times the true damping (measured, issue 12);
2. keeps the pole pairs that are resonances of the chain: lightly damped (damping ratio
   between ``min_damping``, under which a pole pair is a machine tone, and
   ``max_damping``), between ``min_hz`` and ``max_fraction`` of the sample rate, standing
   at least ``min_peak_db`` above the median of the AR spectrum, and not within
   ``min_spacing`` of a stronger one;
3. cancels them with the FIR ``A(z) / A(1)``, ``A(z)`` the product of
   ``1 - 2 r cos(theta) z^-1 + r^2 z^-2`` over the kept pairs: unit gain at low
   frequency, so the de-stress keeps its shape, while each mode's ringing is undone
   and its phase delay with it (timing is the ring's again);
4. refits on the equalised stream to measure what is left (the strongest resonance peak
   remaining) and reports the noise gain of the inverse (its white-noise gain relative
   to its gain at DC); where that inverse would raise the stream's robust spread more
   than ``max_noise_rise`` times (noise behind a low mode), it is followed by a Wiener
   gain ``1 - 2 N / S(f)``, ``S`` the stream's spectrum and ``N`` its white floor, as a
   zero-phase FIR (:func:`wiener_fir`): each frequency weighed by its share of signal,
   the impacts' timing untouched. Known chains undone by the exact Wiener inverse
   (``eval_accuracy.py --oracle``) showed what this gains over moving the poles to a
   gentler damping, which ``wiener=False`` still does, and which is done where the Wiener
   gain gives the impacts no more contrast: then, where the impacts are weak (see
   :data:`WEAK_CONTRAST`), the moved poles act by their gain alone, in the zero-phase
   stage, so that their phase moves neither A nor D (``moved``);
5. where the poles are undone in full, restores in the same zero-phase stage the
   modes' roll-off towards the Nyquist frequency, which the inverse of their poles
   leaves (:func:`rolloff_gain`), unless that raises the noise between the impacts.

A refit after a mode is undone may show a mode the first fit hid behind it; it is taken
where both halves of the stream agree on it, and the modes taken before it are then
each checked alone (``BlindEqualiser._hidden``, ``_seen_alone``).

Where the decays of the stream show no resonance (noise buries them), the estimator gives
the equaliser the impacts it finds (``add_impacts``), and the average of the high-passed
stream around the newest of them, aligned on D, is fitted the same way: a lightly damped
ring most of that average's decay is made of is the chain's, reported as ``ringing`` (the
chain not undone) but not undone (see :data:`SYNC_PASSAGES`).

This is the "fitted modal inverse" of the chain: a full AR pre-whitening would also
whiten the de-stress pulse and destroy the A event; minimum-entropy deconvolution
chooses a filter that sharpens impacts but not one that preserves the pulse before
them. Measured in BENCHMARKS.md (issue 12).

:class:`StreamResampler` brings any input rate to the rate the detector works at, by a
streaming polyphase FIR with its delay compensated, so the detector's time scales are
the same in seconds at 20, 25.6, 51.2 or 102.4 kHz.

Both are pure numerical code with ``fs`` and array arguments; neither logs.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from fractions import Fraction
import math

import numpy as np
import numpy.typing as npt
from scipy import linalg, ndimage, signal
from spall_estimator.detection import kernels
from spall_estimator.detection.detector import hann, mad, median


#: a pole pair at least this damped is a resonance only with a peak of BROAD_PEAK_DB [1]:
#: the decays of a flat sensor's stream gave broad pairs (0.2-0.36) of 9-21.5 dB, chain
#: modes of damping 0.2 at 2-5 kHz 20-77 dB (general model, issue 12)
BROAD_DAMPING = 0.12
#: least AR peak of a broad pole pair [dB]: 22 keeps the flat table at 0.98% mean error
#: (20 dB cancelled the bearing's own ring dynamics on one run: 1.02%), at the cost of
#: the weaker 5 kHz, 0.2-damped modes (that chain 8.1% instead of 4.9%)
BROAD_PEAK_DB = 22.0
#: window of the decay envelope that ends a fitted decay where it rises again [s]
RISE_SECONDS = 0.25e-3
#: rise of that envelope over its least value that marks the next excitation [1]
RISE_FACTOR = 1.5
#: a pole pair under the peak thresholds (min_peak_db, BROAD_PEAK_DB) but at least this
#: high is a resonance where the decays of either half of the fit's stream, fitted
#: apart, give it again within WEAK_AGREEMENT [dB]: behind a 12 kHz mode of damping 0.05
#: (general model, 51.2 kHz) the fit found the mode within 0.5% in 51 of 54 runs, its peak
#: only 4.0-8.4 dB, while a flat sensor's stream gave pole pairs of 3-8.8 dB at 8.8-20
#: kHz (the bearing's own dynamics, which differ from passage to passage)
WEAK_PEAK_DB = 3.0
#: how closely the two halves must agree: relative difference of the frequencies and of
#: the damping ratios [1]. The 12 kHz mode's halves agreed within 1e-4 and 2%, the flat
#: sensor's pairs differed by 0.11-0.9% in frequency (issue 12)
WEAK_AGREEMENT = (5e-4, 0.05)
#: weak pairs are looked for only up to this fraction of the sample rate [1]: the DAQ's
#: anti-aliasing filter rings the same after every impact too, from about 0.4 of the rate
#: (a flat 51.2 kHz stream gave a confirmed pair at 20.4 kHz, 0.399 of it, damping 0.13,
#: 6.2 dB: its inverse made a 0.75 mm spall's flights unresolvable). At 0.35 a housing's
#: 9 kHz mode sampled at 25.6 kHz (0.352) was left, 15 of its 54 runs more than 10% off
WEAK_MAX_FRACTION = 0.375


@dataclass(frozen=True)
class EqualiserSettings:
    """
    Tuning of the blind equaliser; every value in seconds, hertz or dimensionless.

    :param enabled: equalise (True, the default) or pass the stream through unchanged.
    :param order: AR model order [1]; two per mode to be found plus a few for the rest.
    :param fit_seconds: length of stream each fit uses (at most) [s].
    :param first_fit_seconds: the first fit is made as soon as this much has arrived [s]
        (the samples until then are held back, then equalised too).
    :param peak_separation: least time between two impacts found for a fit [s].
    :param segment_seconds: longest decay fitted after each impact [s].
    :param peak_fraction: impacts are peaks over this fraction of the fit's 99.9th
        percentile of absolute values [1].
    :param update_seconds: time between later fits [s].
    :param fit_highpass_hz: high-pass applied before a fit [Hz].
    :param min_hz: lowest resonance frequency equalised [Hz].
    :param max_fraction: highest resonance frequency equalised, as a fraction of the
        sample rate [1].
    :param max_damping: largest damping ratio of a pole pair taken for a resonance [1];
        the bearing's own ring dynamics give broad pole pairs of 0.12-0.22 at 1-9 kHz.
    :param min_damping: smallest one [1]: a pole pair less damped is taken for a steady
        tone, not a mode (a 20 kHz mode of damping 0.02 seen at 51.2 kHz fits at 0.005;
        gear-mesh tones in the short decay segments fit at 0.008-0.15, so this does not
        tell them from modes: see BENCHMARKS.md).
    :param min_spacing: least relative distance in frequency between two resonances;
        of two closer ones, the one with the lower peak is dropped [1].
    :param min_peak_db: least height of its AR spectral peak over the spectrum's
        median [dB].
    :param passes: most fits per update that cancel resonances, each on the stream
        equalised by the previous ones; one more fit then measures what is left [1].
    :param deflate: each of those fits cancels one resonance, the strongest, before the
        next fit (True), or all it finds at once (False) [bool].
    :param target_damping: 0 cancels the modes; a positive damping ratio instead moves
        each mode's poles to it (bounded noise gain, the ringing damped) [1].
    :param max_noise_rise: largest rise of the stream's robust spread (its noise) the
        inverse may cause before it is made gentler (poles moved to 0.1, 0.2, 0.35, 0.5
        damping instead of cancelled) [1].
    :param residual_db: a resonance peak left this high after equalisation marks the
        chain as not undone [dB].
    :param wiener: where the full inverse raises the noise more than ``max_noise_rise``,
        keep it and follow it by a Wiener gain instead of moving the poles [bool].
    :param wiener_seconds: length of the Wiener stage's zero-phase FIR [s]; the
        equaliser's output lags its input by half of it.
    :param tone_db: machine tones (gear mesh, shaft, electrical lines) are removed from
        the stream a fit sees: spectral lines at least this high over the median of the
        spectrum within ``tone_background_hz`` [dB] that are not harmonics of the
        ball-pass frequency (the impacts' own lines); 0 keeps them.
    :param tone_background_hz: half width of the band a line is measured against [Hz].
    :param tone_notch_hz: the tones the latest fit found are also taken out of the
        equalised stream, each by a notch this wide (-3 dB) [Hz]: a motor drive's PWM
        carrier and its sidebands as strong as the impacts raised the detector's noise
        level until no passage was found; 0 leaves them in the stream.
    :param rolloff: where the modes' poles are undone in full, also restore their
        roll-off towards the Nyquist frequency (:func:`rolloff_gain`) [bool].
    """

    enabled: bool = True
    order: int = 10
    fit_seconds: float = 0.5
    first_fit_seconds: float = 0.25
    peak_separation: float = 1e-3
    segment_seconds: float = 1.5e-3
    peak_fraction: float = 0.3
    update_seconds: float = 5.0
    fit_highpass_hz: float = 500.0
    min_hz: float = 1500.0
    max_fraction: float = 0.4
    max_damping: float = 0.25
    min_damping: float = 0.002
    min_spacing: float = 0.15
    min_peak_db: float = 8.5
    passes: int = 4
    deflate: bool = True
    residual_db: float = 30.0
    target_damping: float = 0.0
    max_noise_rise: float = 1.5
    wiener: bool = True
    wiener_seconds: float = 2.5e-3
    tone_db: float = 20.0
    tone_background_hz: float = 50.0
    tone_notch_hz: float = 4.0
    rolloff: bool = True


@dataclass(frozen=True)
class ChainMode:
    """
    A resonance the equaliser found.

    :param frequency: natural frequency [Hz].
    :param damping: damping ratio [1].
    :param peak_db: height of its AR spectral peak over the spectrum's median [dB].
    """

    frequency: float
    damping: float
    peak_db: float


def decay_ar(y: npt.ArrayLike, fs: float, settings: EqualiserSettings
             ) -> npt.NDArray[np.float64] | None:
    """
    Fit one AR model to the decays after the impacts of a signal (covariance method).

    :param y: high-passed acceleration [m/s^2].
    :param fs: sample rate [Hz].
    :param settings: order, peak separation and fraction, segment length.
    :returns: prediction-error filter (``a[0] = 1``), or None with fewer than three
        usable decays.
    """
    y = np.asarray(y, dtype=np.float64)
    order = settings.order
    mag = np.abs(y)
    if y.size < 8 * order or not np.any(mag):
        return None
    sep = max(int(settings.peak_separation * fs), 1)
    tops = signal.find_peaks(mag, height=settings.peak_fraction * np.percentile(mag, 99.9),
                             distance=sep)[0]
    seg = max(int(settings.segment_seconds * fs), 3 * order)
    # a decay ends where the next excitation begins (a bounce, the impact after a
    # de-stress): where its envelope, the largest |y| over the next RISE_SECONDS, rises
    # RISE_FACTOR above its least value since the decay's start; the free decay after
    # that excitation's own peak is fitted too. A fit over the rises gave growing poles
    # in place of the chain's (a 5 kHz mode behind a 3 mm spall: issue 12)
    w = max(int(RISE_SECONDS * fs), 2)
    env = ndimage.maximum_filter1d(mag, w, origin=-(w // 2))
    starts, decays = kernels.decay_rows(env, mag, tops.astype(np.int64), seg, order, w,
                                        RISE_FACTOR)
    if decays < 3:
        return None
    # least squares y[n] = -sum a_k y[n - k] through the R of a QR factorisation of the
    # stacked rows (gathered at once, the decays' spans found by a compiled loop: the
    # Python loop and a sliding-window view a decay took 10-20 ms a fit): stable for the
    # ill-conditioned covariance of narrow-band decays
    return prediction_filter(y[starts[:, None] + np.arange(order + 1)])


def prediction_filter(rows: npt.NDArray[np.float64]) -> npt.NDArray[np.float64] | None:
    """
    Fit the AR model whose rows are ``y[n - order], ..., y[n]`` (covariance method).

    :param rows: array ``(count, order + 1)``: each row the ``order`` samples before one
        predicted sample, then that sample.
    :returns: prediction-error filter (``a[0] = 1``), or None for a singular fit.
    """
    order = rows.shape[1] - 1
    r = linalg.qr(rows, mode='r', check_finite=False)[0][:order + 1]
    if not np.all(np.abs(np.diag(r[:order, :order])) > 0.0):
        return None
    coef = linalg.solve_triangular(r[:order, :order], r[:order, order], check_finite=False)
    # coef[j] multiplies y[n - order + j]: a_k is -coef[order - k]
    return np.concatenate([[1.0], -coef[::-1]])


def fir_response(a: npt.ArrayLike, fs: float, freqs: npt.ArrayLike
                 ) -> npt.NDArray[np.complex128]:
    """
    Frequency response ``A(f) = sum a_k exp(-2 pi i f k / fs)`` of an FIR.

    :param a: taps.
    :param fs: sample rate [Hz].
    :param freqs: frequencies [Hz].
    :returns: the complex response at each frequency [1].
    """
    a = np.asarray(a, dtype=np.float64)
    z = np.exp(-2j * np.pi * np.asarray(freqs, dtype=float) / fs)
    return np.polyval(a[::-1], z)


def ar_spectrum_db(a: npt.ArrayLike, fs: float, freqs: npt.ArrayLike
                   ) -> npt.NDArray[np.float64]:
    """
    Spectrum ``1 / |A(f)|^2`` of an AR model at given frequencies, in dB.

    :param a: prediction-error filter.
    :param fs: sample rate [Hz].
    :param freqs: frequencies [Hz].
    :returns: ``-20 log10 |A|`` at each frequency [dB].
    """
    return -20.0 * np.log10(np.maximum(np.abs(fir_response(a, fs, freqs)), 1e-300))


def pole_pairs(a: npt.ArrayLike, fs: float, settings: EqualiserSettings
               ) -> list[tuple[ChainMode, complex]]:
    """
    Give every pole pair of an AR model in the band and damping range of the chain's modes.

    Each with its peak over the median of the AR spectrum (``ChainMode.peak_db``), not
    yet held against any threshold: :func:`resonances` selects from them, twice for the
    same model where the weak pairs are wanted too (one root finding, one spectrum).

    :param a: prediction-error filter.
    :param fs: sample rate [Hz].
    :param settings: the band (``min_hz``, ``max_fraction``) and damping range.
    :returns: ``(mode, pole)`` for each pair (the pole in the upper half plane), in the
        order of the roots.
    """
    a = np.asarray(a, dtype=np.float64)
    pairs = []
    for p in np.roots(a):
        if p.imag <= 0.0 or abs(p) >= 1.0:
            continue
        s = complex(np.log(p)) * fs
        wn = abs(s)
        zeta = -s.real / wn
        f_d = abs(s.imag) / (2.0 * math.pi)
        if not (settings.min_hz <= f_d <= settings.max_fraction * fs):
            continue
        if not settings.min_damping <= zeta < settings.max_damping:
            continue
        pairs.append((wn / (2.0 * math.pi), zeta, f_d, complex(p)))
    if not pairs:
        return []
    # the spectrum on 1025 frequencies from 0 to fs/2, by one FFT, for its median (an odd
    # count: the partition's middle is numpy's median); the peaks at the pairs' damped
    # frequencies in one evaluation
    spectrum = -20.0 * np.log10(np.maximum(np.abs(np.fft.rfft(a, 2048)), 1e-300))
    peaks = ar_spectrum_db(a, fs, [f_d for _, _, f_d, _ in pairs]) - median(spectrum)
    return [(ChainMode(f_n, zeta, float(peak)), p)
            for (f_n, zeta, _, p), peak in zip(pairs, peaks.tolist())]


def resonances(a: npt.ArrayLike, fs: float, settings: EqualiserSettings,
               peak_db: float | None = None,
               pairs: list[tuple[ChainMode, complex]] | None = None
               ) -> list[tuple[ChainMode, complex]]:
    """
    Find the pole pairs of an AR model that are resonances of the chain.

    :param a: prediction-error filter.
    :param fs: sample rate [Hz].
    :param settings: the selection thresholds.
    :param peak_db: None: a pair's peak must reach ``min_peak_db`` (or
        :data:`BROAD_PEAK_DB` for a broad pair); a number: pairs from this peak up to
        those thresholds, only [dB] (the weak ones, see :data:`WEAK_PEAK_DB`).
    :param pairs: the model's :func:`pole_pairs`, where already found; None: found here.
    :returns: ``(mode, pole)`` for each kept pair (the pole in the upper half plane).
    """
    if pairs is None:
        pairs = pole_pairs(a, fs, settings)
    kept = []
    for mode, pole in pairs:
        peak = mode.peak_db
        floor = settings.min_peak_db if mode.damping < BROAD_DAMPING else BROAD_PEAK_DB
        if (peak < floor) if peak_db is None else not peak_db <= peak < floor:
            continue
        kept.append((mode, pole))
    # a pole pair within min_spacing of a stronger one is the model splitting that mode
    # (seen at 25.6 kHz: 5.0 kHz, damping 0.05, beside 5.66 kHz, 0.11): keep the stronger
    kept.sort(key=lambda mp: -mp[0].peak_db)
    out: list[tuple[ChainMode, complex]] = []
    for mode, pole in kept:
        if all(abs(mode.frequency / m.frequency - 1.0) > settings.min_spacing for m, _ in out):
            out.append((mode, pole))
    return sorted(out, key=lambda mp: mp[0].frequency)


def inverse_fir(poles: list[complex]) -> npt.NDArray[np.float64]:
    """
    FIR that cancels pole pairs, scaled to unit gain at zero frequency.

    :param poles: one pole of each conjugate pair, inside the unit circle.
    :returns: taps, ``2 len(poles) + 1`` of them (``[1.0]`` for none).
    """
    taps = np.ones(1)
    for p in poles:
        taps = np.convolve(taps, [1.0, -2.0 * p.real, abs(p) ** 2])
    return taps / taps.sum()


def noise_gain(taps: npt.ArrayLike) -> float:
    """
    White-noise gain of a unit-DC-gain FIR: ``sqrt(sum(h^2)) / |sum(h)|`` [1].

    :param taps: FIR taps.
    :returns: the gain; 1 for the identity.
    """
    h = np.asarray(taps, dtype=np.float64)
    return float(math.sqrt(float(np.dot(h, h))) / max(abs(float(h.sum())), 1e-300))


#: least white-noise gain of the full inverse at which the Wiener stage is tried [1]:
#: modes under about 4 kHz (gain 17 at 3 kHz, 40 at 2 kHz). Behind 5-8 kHz modes (gain
#: 2-6) moving the poles gave the better widths in noise (phenomenological source:
#: 3.7-14.6% against 9.7-15.6% mean error), behind 2-3 kHz modes the Wiener stage
WIENER_MIN_GAIN = 10.0
#: band whose median spectrum is taken for the white noise floor, as fractions of the
#: sample rate [1]: above the modes the inverse raises most, below the anti-aliasing
WIENER_FLOOR_BAND = (0.25, 0.4)
#: the floor is subtracted this many times over [1]: where the spectrum only just
#: exceeds it, the noise the inverse raised there outweighs what signal is left
WIENER_OVERSUBTRACT = 2.0


def wiener_fir(y: npt.ArrayLike, fs: float, half: int, min_hz: float
               ) -> npt.NDArray[np.float64]:
    """
    Zero-phase FIR of the Wiener gain ``1 - 2 N / S(f)`` of a stream with white noise.

    ``S`` is the stream's spectrum (Welch, ``2 half`` samples a segment) and ``N`` its
    floor, the median of ``S`` in :data:`WIENER_FLOOR_BAND` (behind a chain's modes the
    noise outweighs the signal there), taken :data:`WIENER_OVERSUBTRACT` times; the gain
    is the same before and after an exact inverse of the modes (both spectra are divided
    by ``|H|^2``).
    Below ``min_hz`` (de-stress, ring motion: far above any noise) the gain is one.

    :param y: high-passed acceleration [m/s^2].
    :param fs: sample rate [Hz].
    :param half: half length of the FIR [samples].
    :param min_hz: lowest frequency the gain acts at [Hz].
    :returns: ``2 half + 1`` symmetric taps (Hann-windowed), unit gain at zero frequency.
    """
    y = np.asarray(y, dtype=np.float64)
    f, pxx = signal.welch(y, fs, nperseg=2 * half)
    band = (f >= max(min_hz, WIENER_FLOOR_BAND[0] * fs)) & (f <= WIENER_FLOOR_BAND[1] * fs)
    floor = float(np.median(pxx[band])) if np.any(band) else 0.0
    gain = np.clip(1.0 - WIENER_OVERSUBTRACT * floor / np.maximum(pxx, 1e-300), 0.0, 1.0)
    gain[f < min_hz] = 1.0
    return zero_phase_fir(gain, half)


def zero_phase_fir(gain: npt.ArrayLike, half: int) -> npt.NDArray[np.float64]:
    """
    Symmetric FIR of a real gain given on the ``half + 1`` frequencies ``k fs / (2 half)``.

    :param gain: the gain from zero to the Nyquist frequency [1].
    :param half: half length of the FIR [samples].
    :returns: ``2 half + 1`` taps (Hann-windowed), unit gain at zero frequency.
    """
    w = np.fft.fftshift(np.fft.irfft(np.asarray(gain, dtype=np.float64), 2 * half))
    taps = np.concatenate([w, w[:1]]) * np.hanning(2 * half + 3)[1:-1]
    return taps / taps.sum()


#: largest gain the roll-off correction gives [1] (+12 dB)
ROLLOFF_MAX_GAIN = 4.0
#: largest rise of the stream's robust spread (its noise) the correction may cause [1]
ROLLOFF_MAX_RISE = 1.1
#: the DAQ's passband, as a fraction of the sample rate: above it its anti-aliasing filter
#: leaves only noise [1]
DAQ_PASSBAND = 0.45
#: band of the roll-off correction, as fractions of the sample rate [1]: in full up to
#: the first, faded out (raised cosine) by the second, where the DAQ's anti-aliasing
#: filter leaves only noise
ROLLOFF_BAND = (0.4, DAQ_PASSBAND)


def rolloff_gain(modes: tuple[ChainMode, ...] | list[ChainMode], fs: float,
                 freqs: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """
    Give the gain that restores what the inverse of the modes' poles leaves low-passed.

    A mode of the chain is analogue, the base-excitation transmissibility
    ``T(s) = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2)`` (:mod:`simulation.chain`):
    above its frequency its response keeps falling towards the Nyquist frequency, which
    the digital inverse of its poles, ``A(z) / A(1)``, does not undo: ``T A / A(1)`` is a
    delay of about a sample and, for a lightly damped mode, a roll-off that hardly
    depends on the mode, -7 dB at 0.4 of the rate (a 10 kHz mode of damping 0.05: -1.6 dB
    at 10 kHz sampled at 51.2 kHz, -7.1 dB sampled at 25.6 kHz), which takes the
    sharpness off each impact. The gain is ``1 / |T A / A(1)|`` over the modes, at most
    :data:`ROLLOFF_MAX_GAIN`, faded to one over :data:`ROLLOFF_BAND`.

    :param modes: the modes undone.
    :param fs: sample rate [Hz].
    :param freqs: frequencies [Hz].
    :returns: the gain at each frequency [1].
    """
    f = np.asarray(freqs, dtype=np.float64)
    s = 2j * np.pi * f
    z = np.exp(-2j * np.pi * f / fs)
    left = np.ones(f.shape, dtype=complex)
    for m in modes:
        w = 2.0 * math.pi * m.frequency
        pole = complex(np.exp(w * complex(-m.damping, math.sqrt(1.0 - m.damping ** 2)) / fs))
        a = np.array([1.0, -2.0 * pole.real, abs(pole) ** 2])
        zw = 2.0 * m.damping * w
        left *= (zw * s + w * w) / (s * s + zw * s + w * w) \
            * (a[0] + a[1] * z + a[2] * z * z) / a.sum()
    gain = np.minimum(1.0 / np.maximum(np.abs(left), 1e-12), ROLLOFF_MAX_GAIN)
    lo, hi = ROLLOFF_BAND[0] * fs, ROLLOFF_BAND[1] * fs
    fade = np.clip((hi - f) / (hi - lo), 0.0, 1.0)
    fade = 0.5 - 0.5 * np.cos(np.pi * fade)
    return 1.0 + (gain - 1.0) * fade


#: a line within this many frequency bins of a ball-pass harmonic is the impacts' own [1];
#: one further off is told by its steadiness (TONE_STEADY) alone. Until 2026-12-23 a line
#: within 0.3% of a harmonic was the impacts' own too (the cage's mean slip moves the
#: harmonics): at 8 kHz and 20 rps that is two thirds of all frequencies, and a PWM
#: carrier 8 Hz (4 bins) beside a harmonic, steady to 0.003 where the impacts' lines are
#: at 0.46-9, was fitted as an 8 kHz mode instead (2 mm read -4.3% with the carrier at a
#: tenth of the impact, -6.7% at 0.3, unflagged) (BENCHMARKS.md)
TONE_COMB_BINS = 1.5
#: searches for tones per fit, each on the record without the tones found before [1]
TONE_PASSES = 3
#: tones are looked for up to this fraction of the rate: the DAQ's passband, above the
#: modes' band (max_fraction), since a tone there reaches the detector too (a drive
#: switching at 22 kHz, sampled at 51.2 kHz: 77 of 138 passages found, flagged, until
#: 2026-12-24) [1]
TONE_MAX_FRACTION = DAQ_PASSBAND
#: each notch that takes a tone out of the stream is first run over this much of the
#: stream before it (from rest), so that it starts without a transient: a 4 Hz notch's
#: transient decays by exp(-pi 4 Hz t), 2e-3 in 0.5 s [s]
TONE_NOTCH_WARM_SECONDS = 0.5
#: golden-section steps refining a tone's frequency (0.618 ** 16: 5e-4 of a bin) [1]
TONE_SEARCH_STEPS = 16
#: window of the envelope that tells the quiet samples between the impacts [s]
TONE_QUIET_SECONDS = 1e-3
#: a sample is quiet where that envelope is at most this many times its median [1]
TONE_QUIET_FACTOR = 2.0
#: a steady tone's amplitude on the quiet samples differs from that on all by at most
#: this share of it: gear-mesh lines 0.006-0.045 on both sources, lines of impacts that
#: differ from passage to passage 0.15-900, lines of a 2 kHz mode's long ringing 0.08
#: (issue 12; at 0.25 a line at 0.17 was taken at 25.6 kHz and its subtraction fitted
#: as a 3.4 kHz mode) [1]
TONE_STEADY = 0.1


def _sinusoid(y: npt.NDArray[np.float64], fs: float, f: float,
              weights: npt.NDArray[np.float64]
              ) -> tuple[float, npt.NDArray[np.float64]]:
    """
    Fit ``a cos + b sin`` at ``f`` [Hz] to ``y`` by weighted least squares.

    By the two normal equations (the weighted cosine and sine are all but orthogonal
    between 500 Hz and 0.4 of the rate: well conditioned), not a general least-squares
    solver: the golden-section search calls this some 18 times a tone and fit, and a
    PWM carrier with four sidebands took 0.47 s of a 20 s stream's 0.71 s that way.

    :returns: the weighted energy left [(m/s^2)^2] and the fitted sinusoid [m/s^2].
    """
    phase = 2.0 * math.pi * f / fs * np.arange(y.size)
    cos, sin = np.cos(phase), np.sin(phase)
    wc, ws = weights * cos, weights * sin
    cs = float(np.dot(wc, sin))
    gram = np.array([[float(np.dot(wc, cos)), cs], [cs, float(np.dot(ws, sin))]])
    coef = np.linalg.solve(gram, [float(np.dot(wc, y)), float(np.dot(ws, y))])
    part = coef[0] * cos + coef[1] * sin
    left = y - part
    return float(np.dot(weights * left, left)), part


def machine_tones(y: npt.ArrayLike, fs: float, ball_pass_hz: float | None, min_db: float,
                  background_hz: float, band: tuple[float, float]
                  ) -> npt.NDArray[np.float64]:
    """
    Find steady machine tones: narrow spectral lines that are not the impacts' own.

    A tone (gear mesh, shaft harmonic, electrical line) is a line one frequency bin
    wide in the Hann-windowed spectrum of a stream; a chain's mode, damped at least
    0.002, is broader than the band it is measured against. Two kinds of line are the
    impacts' own and not taken: those on the harmonics of the ball-pass frequency
    (sharp where the cage does not slip), and those that are not steady, whose
    amplitude on the quiet samples alone (away from the impacts: where the
    largest ``|y|`` within :data:`TONE_QUIET_SECONDS` is at most :data:`TONE_QUIET_FACTOR`
    times its median) differs from the one on all by more than
    :data:`TONE_STEADY` of it (impacts that differ from passage to passage make such
    lines between the harmonics: seen on the phenomenological source).

    :param y: acceleration [m/s^2], a second or less of steady speed.
    :param fs: sample rate [Hz].
    :param ball_pass_hz: ball-pass frequency of the outer race [Hz]; None: no tones are
        looked for (the impacts' lines could not be told apart).
    :param min_db: least height of a line over the median spectrum within
        ``background_hz`` of it [dB].
    :param background_hz: half width of that band [Hz].
    :param band: lowest and highest frequency looked at [Hz].
    :returns: the tones' frequencies [Hz], ascending (parabolic interpolation of the
        log spectrum around each line's bin).
    """
    y = np.asarray(y, dtype=np.float64)
    if ball_pass_hz is None or not ball_pass_hz > 0.0 or y.size < 64:
        return np.zeros(0)
    n = y.size
    df = fs / n
    y = y - y.mean()
    window = hann(n)
    spectrum = np.fft.rfft(y * window)
    power = np.abs(spectrum) ** 2
    half = max(int(background_hz / df), 8)
    background = ndimage.median_filter(power, 2 * half + 1, mode='nearest')
    tops = signal.find_peaks(power, distance=3)[0]
    lo, hi = max(int(band[0] / df), 1), min(int(band[1] / df), power.size - 2)
    tops = tops[(tops >= lo) & (tops <= hi)]
    tops = tops[power[tops] >= 10.0 ** (0.1 * min_db) * np.maximum(background[tops], 1e-300)]
    if not tops.size:
        return np.zeros(0)
    lp = np.log(np.maximum(power, 1e-300))
    den = lp[tops - 1] - 2.0 * lp[tops] + lp[tops + 1]
    # the log spectrum's parabola through the line's bin and its neighbours
    curved = den < 0.0
    shift = np.where(curved, 0.5 * (lp[tops - 1] - lp[tops + 1]) / np.where(curved, den, -1.0),
                     0.0)
    freqs = (tops + shift) * df
    k = np.round(freqs / ball_pass_hz)
    off = np.abs(freqs - k * ball_pass_hz)
    tones = ~((k >= 1) & (off <= TONE_COMB_BINS * df))
    # steady: the line's amplitude on the quiet samples (each window's spectrum at the
    # line's bin over the window's sum) is that on all of them
    env = ndimage.maximum_filter1d(np.abs(y), max(int(TONE_QUIET_SECONDS * fs), 1))
    quiet = window * (env <= TONE_QUIET_FACTOR * np.median(env))
    whole = spectrum[tops] / window.sum()
    calm = np.fft.rfft(y * quiet)[tops] / max(quiet.sum(), 1e-300)
    tones &= np.abs(calm - whole) <= TONE_STEADY * np.abs(whole)
    return np.sort(freqs[tones])


def remove_tones(y: npt.ArrayLike, fs: float, freqs: npt.ArrayLike
                 ) -> npt.NDArray[np.float64]:
    """
    Subtract steady tones from a record, each fitted by least squares.

    Each tone's frequency is refined (golden-section search within half a frequency
    bin of the one given) to the one that leaves the least energy, then its sine and
    cosine are fitted (weighted by a Hann window) and subtracted; neighbouring lines
    (the impacts' harmonics, a bin or more away) are left as they were, which a notch
    filter would not do.

    :param y: acceleration [m/s^2].
    :param fs: sample rate [Hz].
    :param freqs: the tones [Hz], roughly (within half a bin, ``fs / len(y)``).
    :returns: the record without them [m/s^2].
    """
    y = np.array(y, dtype=np.float64)
    freqs = np.asarray(freqs, dtype=np.float64)
    if not freqs.size or y.size < 8:
        return y
    bin_hz = fs / y.size
    # weighted by a Hann window: the impacts' strong lines a few bins away would leak
    # into a plain least-squares fit (by the sinc's sidelobes, 3% of a line 10 bins off)
    window = hann(y.size)
    ratio = 0.5 * (math.sqrt(5.0) - 1.0)
    for f0 in freqs.tolist():
        lo, hi = f0 - 0.5 * bin_hz, f0 + 0.5 * bin_hz
        a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
        left_a, left_b = _sinusoid(y, fs, a, window)[0], _sinusoid(y, fs, b, window)[0]
        for step in range(TONE_SEARCH_STEPS):
            last = step == TONE_SEARCH_STEPS - 1
            # each step keeps one inner point of the last (the golden ratio's property)
            if left_a < left_b:
                hi, b, left_b = b, a, left_a
                a = hi - ratio * (hi - lo)
                left_a = math.inf if last else _sinusoid(y, fs, a, window)[0]
            else:
                lo, a, left_a = a, b, left_b
                b = lo + ratio * (hi - lo)
                left_b = math.inf if last else _sinusoid(y, fs, b, window)[0]
        y -= _sinusoid(y, fs, 0.5 * (lo + hi), window)[1]
    return y


#: sharp contrast (:func:`_contrast`) under which the impacts are weak [1] (white noise
#: alone: 4.9): there the moved poles act by their gain alone, zero phase. Applied
#: causally, the resonance they leave leads the de-stress by its group delay at low
#: frequencies and delays the impact's extreme (8 kHz, damping 0.05 moved to 0.1: -0.78
#: and +0.45 samples, an analytic case), and its ring after each weak impact had passages
#: take a later cycle for D (5 kHz modes, noise of a tenth of the impact: 17-45% wide);
#: zero phase, that ring lies on both sides of each impact, and its lobe before a strong
#: one was taken for A where the de-stress is weak (8 kHz, 4.5 mm, 14.37 kg: 24 of 40
#: passages 70 us long), so strong impacts keep the causal poles. The contrast is that of
#: the stream with the resonant peak cut to one: behind 8 kHz modes in such noise 8-12,
#: behind 5 kHz modes 5-6
WEAK_CONTRAST = 7.0


def _contrast(y: npt.NDArray[np.float64]) -> float:
    """
    Sharp contrast of a stream: its strongest steps (99.9th percentile) over their spread.

    Steps (first differences), as the detector finds impacts by their sharp spike, not by
    their height alone: a smoothing that lowers the noise lowers their spikes too.
    """
    d = np.diff(y)
    return float(np.percentile(np.abs(d), 99.9)) / max(mad(d), 1e-300)


class BlindEqualiser:
    """
    Streaming blind inverse of the chain's resonances (see the module docstring).

    The first ``fit_seconds`` of a stream are held back until the first fit, so they
    too are equalised; after that the output follows the input sample for sample,
    ``delay`` samples behind it (the Wiener stage's half length; output sample ``k`` is
    input sample ``k`` equalised).
    Refits happen at fixed sample counts, so the output does not depend on how the
    stream was cut into frames.

    :param fs: sample rate [Hz].
    :param settings: tuning.
    """

    def __init__(self, fs: float, settings: EqualiserSettings | None = None) -> None:
        if not (fs > 0.0 and math.isfinite(fs)):
            raise ValueError(f'sample rate must be a positive number of Hz, got {fs!r}')
        self.fs = float(fs)
        self.settings = settings or EqualiserSettings()
        s = self.settings
        self._n_fit = max(int(round(s.fit_seconds * self.fs)), 64 * s.order)
        self._n_first = min(max(int(round(s.first_fit_seconds * self.fs)), 64 * s.order),
                            self._n_fit)
        self._n_update = max(int(round(s.update_seconds * self.fs)), 1)
        self._hp = signal.butter(2, s.fit_highpass_hz, 'highpass', fs=self.fs, output='sos')
        self.modes: tuple[ChainMode, ...] = ()
        #: height of the strongest resonance peak left after equalisation [dB]
        self.residual_db = 0.0
        self.taps = np.ones(1)
        self.den = np.ones(1)
        #: damping ratio the modes' poles were moved to (0: cancelled) [1]
        self.target = 0.0
        #: the moved poles' denominator (unit gain at zero frequency) where they act by
        #: their gain alone in the zero-phase stage, for weak impacts (``[1.0]``: poles
        #: cancelled, or moved causally in ``den``; see :data:`WEAK_CONTRAST`)
        self.moved = np.ones(1)
        #: the zero-phase stage (Wiener gain, roll-off restored, or both): a symmetric
        #: FIR of ``2 delay + 1`` taps (``[1.0]``: none)
        self.wiener = np.ones(1)
        #: samples the output lags the input by (the Wiener stage's half length) [1]
        self.delay = int(round(0.5 * s.wiener_seconds * self.fs)) if s.enabled else 0
        #: machine tones removed before the latest fit [Hz]
        self.tones = np.zeros(0)
        #: the notches that take them out of the stream (second-order sections), for the
        #: tones ``_notched`` [Hz]
        self._notch = np.zeros((0, 6))
        self._notched = np.zeros(0)
        self._warm_samples = max(int(round(TONE_NOTCH_WARM_SECONDS * self.fs)), 1)
        #: ball-pass frequency of the outer race last given [Hz], None if never
        self.ball_pass_hz: float | None = None
        self.fits = 0
        #: a resonance the average of the impacts' segments shows where the decays of the
        #: stream showed none: left in the stream (undoing it there took the impacts into
        #: the noise), it marks the chain as not undone
        self.ringing: tuple[ChainMode, ...] = ()
        #: the strongest light pole pair of the impacts' average at the latest check, with
        #: the share of the average's decay its ring explains: ``(mode, pole, share)``
        #: (the pole in the upper half plane, at the stream's rate), None where the check
        #: found none; kept whatever the share (``ringing`` needs SYNC_MIN_SHARE)
        self.sync_ring: tuple[ChainMode, complex, float] | None = None
        self._pre = max(int(round(SYNC_PRE_SECONDS * self.fs)), 1)
        self._post = max(int(round(s.segment_seconds * self.fs)), 3 * s.order)
        self._n_check = max(int(round(SYNC_CHECK_SECONDS * self.fs)), 1)
        #: high-passed segments around the impacts the detector found (add_impacts), each
        #: with D past its sample [1], until a check transforms them
        self._sync_raw: deque[tuple[npt.NDArray[np.float64], float]] = \
            deque(maxlen=SYNC_PASSAGES)
        #: the spectra of the older ones, each shifted by its D's fraction of a sample: a
        #: segment is transformed once, not at every check (the check took a quarter of a
        #: clean stream's offline time, 1.8 ms a second of stream)
        self._sync_spec: deque[npt.NDArray[np.complex128]] = deque(maxlen=SYNC_PASSAGES)
        self.reset()

    def reset(self) -> None:
        """Break the stream (a gap): the filter starts afresh; the modes found are kept."""
        self._hist = np.zeros(0)       # the latest input samples, for the next fit
        self._zi = np.zeros(0)         # the filter's state
        self._x_last = np.zeros(0)     # its latest inputs and outputs
        self._y_last = np.zeros(0)
        self._held: list[npt.NDArray[np.float64]] = []
        self._w_hist = np.zeros(2 * self.delay)   # the Wiener stage's latest inputs
        self._skip = self.delay                   # its outputs from before the stream
        self._primed = self.fits > 0 or not self.settings.enabled
        # samples until the next fit: the first as soon as a fit's worth has arrived
        self._countdown = self._n_update if self._primed else self._n_first
        self._check = self._n_check
        self._n_in = 0                            # input samples since the reset
        self._hp_zi = np.zeros((self._hp.shape[0], 2))
        self._hp_hist = np.zeros(0)               # the latest of them high-passed
        self._pending: list[float] = []           # impacts whose segment is not in yet
        self._notch_zi = np.zeros((self._notch.shape[0], 2))
        # the latest outputs before the notches, at least TONE_NOTCH_WARM_SECONDS of them
        # (joined only when new notches are warmed on them)
        self._pre_notch: deque[npt.NDArray[np.float64]] = deque()
        self._pre_notch_n = 0

    @property
    def noise_gain(self) -> float:
        """White-noise gain of the current inverse relative to its DC gain [1]."""
        if self.den.size == 1:
            return noise_gain(self.taps)
        h = signal.lfilter(self.taps, self.den, np.r_[1.0, np.zeros(int(0.01 * self.fs))])
        return noise_gain(h)

    @property
    def undone(self) -> bool:
        """Whether no resonance is left after equalisation, nor in the impacts' average [bool]."""
        return self.residual_db < self.settings.residual_db and not self.ringing

    def add_impacts(self, indices: npt.ArrayLike) -> None:
        """
        Note where the detector found impacts, for the synchronous average.

        :param indices: input samples (counted from the start or the last reset, with
            their fraction) at the impacts' D [1]; ones whose segment has left the history
            are ignored.
        """
        if self.settings.enabled:
            self._pending.extend(np.asarray(indices, dtype=float).ravel().tolist())
            self._collect()

    @property
    def sync_count(self) -> int:
        """Segments around impacts kept for the synchronous average [1]."""
        return min(len(self._sync_spec) + len(self._sync_raw), SYNC_PASSAGES)

    def _collect(self) -> None:
        """Move the pending impacts whose whole segment has arrived into the average's."""
        first = self._n_in - self._hp_hist.size
        keep = []
        for at in self._pending:
            n = math.floor(at)
            lo, hi = n - self._pre - SYNC_PAD, n + self._post + SYNC_PAD
            if lo < first:
                continue
            if hi > self._n_in:
                keep.append(at)
                continue
            self._sync_raw.append((self._hp_hist[lo - first:hi - first].copy(), at - n))
        self._pending = keep

    def process(self, x: npt.ArrayLike, ball_pass_hz: float | None = None
                ) -> npt.NDArray[np.float64]:
        """
        Equalise the next samples.

        :param x: sensor acceleration [m/s^2], consecutive with the previous call.
        :param ball_pass_hz: ball-pass frequency of the outer race [Hz] during them, so
            the fits can tell machine tones from the impacts' own lines; None: the last
            one given (no tones are removed if none ever was).
        :returns: equalised acceleration [m/s^2]: as many samples as given (the first
            call ``delay`` fewer), except while the first fit waits for its data (then
            none, and all of them once it is made); disabled, the input itself.
        """
        x = np.asarray(x, dtype=np.float64)
        if not self.settings.enabled:
            return x
        if ball_pass_hz is not None:
            self.ball_pass_hz = float(ball_pass_hz)
        out = []
        n_in = x.size
        while x.size:
            take = min(x.size, self._countdown)
            part, x = x[:take], x[take:]
            self._hist = np.concatenate([self._hist, part])[-self._n_fit:]
            hp, self._hp_zi = kernels.sos_filter(self._hp, part, self._hp_zi)
            self._hp_hist = np.concatenate([self._hp_hist, hp])[-self._n_fit:]
            self._n_in += take
            self._countdown -= take
            if self._primed:
                out.append(self._apply(part))
            else:
                self._held.append(part)
            if self._countdown == 0:
                self._countdown = self._n_update
                if self._hist.size >= self._n_first and not self._fit() and \
                        self._hist.size < self._n_fit:
                    # too few decays yet (a slow shaft): again once the history is longer
                    self._countdown = self._n_first
                if not self._primed:
                    self._primed = True
                    out.append(self._apply(np.concatenate(self._held)))
                    self._held = []
        self._collect()
        if out:
            out = [self._without_tones(np.concatenate(out))]
        if self._primed and not self.modes and not self.ringing:
            self._check -= n_in
            if self._check <= 0:
                self._check = self._n_check
                self.ringing = tuple(m for m, _ in self._sync_modes())
        return np.concatenate(out) if out else np.zeros(0)

    def _without_tones(self, y: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """
        Take the latest fit's tones out of equalised samples, by a notch each.

        A new set of tones gets new notches, their state that of notches run over the
        stream's last :data:`TONE_NOTCH_WARM_SECONDS` (no transient).

        :param y: equalised acceleration [m/s^2], consecutive with the previous call.
        :returns: the same without the tones [m/s^2].
        """
        bw = self.settings.tone_notch_hz
        tones = self.tones if bw > 0.0 else np.zeros(0)
        if not np.array_equal(tones, self._notched):
            self._notched = tones.copy()
            rows = []
            for f in tones.tolist():
                if 0.0 < f < 0.5 * self.fs:
                    b, a = signal.iirnotch(f, f / bw, self.fs)
                    rows.append(np.concatenate([b, a]))
            self._notch = np.array(rows).reshape(-1, 6)
            self._notch_zi = np.zeros((self._notch.shape[0], 2))
            if self._notch.size and self._pre_notch:
                last = np.concatenate(self._pre_notch)[-self._warm_samples:]
                self._notch_zi = kernels.sos_filter(self._notch, last, self._notch_zi)[1]
        self._pre_notch.append(y)
        self._pre_notch_n += y.size
        while self._pre_notch_n - self._pre_notch[0].size >= self._warm_samples:
            self._pre_notch_n -= self._pre_notch.popleft().size
        if not self._notch.size:
            return y
        out, self._notch_zi = kernels.sos_filter(self._notch, y, self._notch_zi)
        return out

    def _apply(self, x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        if self.taps.size == 1 and self.den.size == 1:
            out = x * (self.taps[0] / self.den[0])
        else:
            if self._zi.size != max(self.taps.size, self.den.size) - 1:
                # a new filter: its state from the last inputs and outputs (no transient)
                self._zi = signal.lfiltic(self.taps, self.den, self._y_last[::-1],
                                          self._x_last[::-1])
            out, self._zi = signal.lfilter(self.taps, self.den, x, zi=self._zi)
        self._x_last = np.concatenate([self._x_last, x])[-8 * len(self.modes) - 8:]
        self._y_last = np.concatenate([self._y_last, out])[-8 * len(self.modes) - 8:]
        if not self.delay:
            return out
        # the Wiener stage (zero phase) or, without one, its delay alone
        buf = np.concatenate([self._w_hist, out])
        self._w_hist = buf[buf.size - 2 * self.delay:]
        if self.wiener.size > 1:
            out = np.convolve(buf, self.wiener, mode='valid')
        else:
            out = buf[self.delay:buf.size - self.delay]
        if self._skip:
            cut = min(self._skip, out.size)
            out, self._skip = out[cut:], self._skip - cut
        return out

    def _fit(self) -> bool:
        """Fit the chain to the history; return whether it had decays enough to fit."""
        s = self.settings
        y = kernels.sos_filter(self._hp, self._hist, np.zeros((self._hp.shape[0], 2)))[0]
        y = y[int(0.005 * self.fs):]  # the filter's start-up transient
        self.tones = np.zeros(0)
        if s.tone_db > 0.0:
            # steady tones fit as undamped modes and their inverse cuts the impacts'
            # spectrum there (a 37-tooth gear mesh: issue 12); the fit sees them subtracted
            # again on what is left, while that finds more: a line beside a far stronger
            # one (a PWM carrier's sidebands, 40 dB under it) looks unsteady until the
            # strong one is gone (its leakage through the quiet samples' ragged window)
            for _ in range(TONE_PASSES):
                more = machine_tones(y, self.fs, self.ball_pass_hz, s.tone_db,
                                     s.tone_background_hz,
                                     (s.fit_highpass_hz, TONE_MAX_FRACTION * self.fs))
                # (a line within TONE_COMB_BINS of one found is that one's remainder)
                near = TONE_COMB_BINS * self.fs / y.size
                more = np.array([f for f in more.tolist()
                                 if not np.any(np.abs(self.tones - f) < near)])
                if not more.size:
                    break
                y = remove_tones(y, self.fs, more)
                self.tones = np.sort(np.concatenate([self.tones, more]))
        poles: list[complex] = []
        modes: list[ChainMode] = []
        candidates: list[tuple[ChainMode, complex]] = []
        residual = 0.0
        y0 = y
        fitted = False
        hidden: list[ChainMode] = []
        for k in range(s.passes + 1):
            if not np.any(y):
                break
            a = decay_ar(y, self.fs, s)
            if a is None:
                break
            fitted = True
            found = self._resonances(a, y)
            if k == s.passes or not found:
                residual = max([m.peak_db for m, _ in found], default=0.0)
                break
            if s.deflate:
                # the strongest resonance alone, then a refit: the AR model fitted to
                # decays that one mode dominates spends its other poles on that mode's
                # residue (a 2 kHz mode of damping 0.02 came with a pole pair at 8-10 kHz,
                # damping 0.1-0.15, that is not in the chain: its inverse took 12-24% off
                # the widths). The first fit's other resonances are taken, strongest
                # first, as long as a refit still finds them; one only a refit finds is
                # not (the bearing's own ring motion, at 1.5-4.6 kHz, took 40-80% off
                # some widths)
                if k == 0:
                    take = max(found, key=lambda mp: mp[0].peak_db)
                    candidates = [mp for mp in found if mp is not take]
                else:
                    confirmed = [(c, mp) for c in candidates for mp in found
                                 if abs(mp[0].frequency / c[0].frequency - 1.0)
                                 <= s.min_spacing]
                    if confirmed:
                        c, take = max(confirmed, key=lambda cm: cm[1][0].peak_db)
                        candidates = [mp for mp in candidates if mp is not c]
                    else:
                        fresh = self._hidden(found, modes, y)
                        if not fresh:
                            residual = max([m.peak_db for m, _ in found], default=0.0)
                            break
                        take = max(fresh, key=lambda mp: mp[0].peak_db)
                        hidden.append(take[0])
                found = [take]
            for mode, pole in found:
                modes.append(mode)
                poles.append(pole)
            y = signal.lfilter(inverse_fir([p for _, p in found]), [1.0], y)
        if hidden:
            # a pair taken before a hidden mode was found may have been that mode merged
            # with the bearing's ring (4.1 kHz, damping 0.11, before a 5 kHz mode of 0.05
            # at 25.6 kHz: both undone, the width 16% short): each must be found again
            # in the stream with all the others undone
            kept = [j for j, m in enumerate(modes) if m in hidden
                    or self._seen_alone(j, poles, y0)]
            modes, poles = [modes[j] for j in kept], [poles[j] for j in kept]
        # nothing in the decays of the stream: the average of the impacts' segments may
        # still show a ring (not undone: see SYNC_PASSAGES)
        self.ringing = () if modes else tuple(m for m, _ in self._sync_modes())
        self.modes = tuple(sorted(modes, key=lambda m: m.frequency))
        self.residual_db = residual
        # the full inverse unless it raises the stream's robust spread (noise, between the
        # impacts) by more than max_noise_rise: then the poles are moved to the least
        # damping that keeps it (a noisy stream gets a gentler inverse)
        spread = mad(y0)
        num = inverse_fir(poles)
        den = np.ones(1)
        self.wiener = np.ones(1)
        outs = []
        for z_t in (s.target_damping,) + tuple(z for z in _TARGETS if z > s.target_damping):
            den = self._targets(modes, z_t)
            if not modes:
                break
            outs.append(signal.lfilter(num, den, y0))
            if mad(outs[-1]) <= s.max_noise_rise * spread:
                break
        if modes and z_t != s.target_damping and s.wiener and self.delay and \
                noise_gain(num) >= WIENER_MIN_GAIN:
            # or the full inverse followed by the gain that weighs each frequency by its
            # share of signal, where that gives the impacts more contrast over the noise
            # (low modes, whose inverse raises the noise most)
            taps = wiener_fir(y0, self.fs, self.delay, s.min_hz)
            full = outs[0] if s.target_damping == 0.0 else signal.lfilter(num, [1.0], y0)
            if _contrast(np.convolve(full, taps, mode='same')) > _contrast(outs[-1]):
                self.wiener, den, z_t = taps, np.ones(1), s.target_damping
        self.moved = np.ones(1)
        if modes and z_t > 0.0 and self.wiener.size == 1 and self.delay:
            # weak impacts: the moved poles by their gain alone, zero phase
            f = np.arange(self.delay + 1) * self.fs / (2 * self.delay)
            gain = 1.0 / np.maximum(np.abs(fir_response(den, self.fs, f)), 1e-12)
            cut = zero_phase_fir(np.minimum(gain, 1.0), self.delay)
            full = outs[0] if s.target_damping == 0.0 else signal.lfilter(num, [1.0], y0)
            if _contrast(np.convolve(full, cut, mode='same')) < WEAK_CONTRAST:
                self.wiener = zero_phase_fir(gain, self.delay)
                self.moved, den = den, np.ones(1)
        if s.rolloff and modes and z_t == 0.0 and self.delay:
            # the poles undone in full: the modes' roll-off towards the Nyquist frequency
            # is restored too, by the zero-phase stage (with the Wiener gain, if any)
            f = np.arange(self.delay + 1) * self.fs / (2 * self.delay)
            gain = rolloff_gain(modes, self.fs, f)
            if self.wiener.size > 1:
                gain = gain * np.abs(np.fft.rfft(np.fft.ifftshift(self.wiener[:-1])))
            taps = zero_phase_fir(gain, self.delay)
            full = outs[0]
            if self.wiener.size > 1:
                full = np.convolve(full, self.wiener, mode='same')
            # not where it raises the noise between the impacts: a clean stream's spread
            # moved by under 3%, one with white noise of a tenth of the impact rose by
            # 28-31% (and behind a 5 kHz mode the correction gave the noise's ring a
            # cycle more: widths 15-17% wide where they were within 2%)
            if mad(np.convolve(full, taps, mode='same')) <= ROLLOFF_MAX_RISE * mad(full):
                self.wiener = taps
        self.target = z_t if modes else 0.0
        self.taps, self.den = num, den
        self._zi = np.zeros(0)  # rebuilt from the last samples by _apply
        self.fits += 1
        return fitted

    def _resonances(self, a: npt.NDArray[np.float64], y: npt.NDArray[np.float64]
                    ) -> list[tuple[ChainMode, complex]]:
        """
        Give the resonances of the fit ``a`` to ``y``, and the weak ones both halves confirm.

        A weak pole pair (its peak from :data:`WEAK_PEAK_DB` up to the thresholds, under
        :data:`WEAK_MAX_FRACTION` of the rate) is taken where the decays of each half of
        ``y``, fitted apart, give the same pair within :data:`WEAK_AGREEMENT`: a chain's
        mode rings the same after every impact, the bearing's own dynamics do not.
        """
        s = self.settings
        pairs = pole_pairs(a, self.fs, s)
        found = resonances(a, self.fs, s, pairs=pairs)
        weak = [mp for mp in resonances(a, self.fs, s, WEAK_PEAK_DB, pairs)
                if mp[0].frequency <= WEAK_MAX_FRACTION * self.fs
                and all(abs(mp[0].frequency / m.frequency - 1.0) > s.min_spacing
                        for m, _ in found)]
        if not weak:
            return found
        found += self._both_halves(weak, y)
        return sorted(found, key=lambda mp: mp[0].frequency)

    def _hidden(self, found: list[tuple[ChainMode, complex]], modes: list[ChainMode],
                y: npt.NDArray[np.float64]) -> list[tuple[ChainMode, complex]]:
        """
        Give the refit's pairs that are modes the first fit hid behind the ones undone.

        A mode above a stronger, lower one (a 9 kHz mode behind a 3 kHz one at 25.6 kHz:
        fitted exactly, its peak 0.7 dB over the spectrum's median) stands out once that
        one is undone; it is taken where both halves of ``y`` give it again, as a weak
        pair is. Not one beside or below the modes undone: the bearing's own ring motion,
        as steady as a mode in both halves, rises there once a low mode's inverse lifts
        it (1.6 kHz behind a 2 kHz mode, a 4.5 mm spall read 67% short); nor a broad one
        (at least :data:`BROAD_DAMPING`): the phenomenological source's impact pulse, the
        same every passage, gave steady pairs of 0.13-0.17 at 7.3-8.3 kHz (widths 7-14%
        short); and only behind modes that stood over the thresholds: the inverse of a
        weak pair that is not in the chain leaves a dip that the refit models with new
        pairs (12.8 and 17.6 kHz behind an 8.3 kHz pair of 5.4 dB, 10% short).
        """
        s = self.settings
        if not all(m.peak_db >= (s.min_peak_db if m.damping < BROAD_DAMPING
                                 else BROAD_PEAK_DB) for m in modes):
            return []
        top = max(m.frequency for m in modes) * (1.0 + s.min_spacing)
        return self._both_halves(
            [mp for mp in found if mp[0].damping < BROAD_DAMPING and top < mp[0].frequency], y)

    def _seen_alone(self, j: int, poles: list[complex], y: npt.NDArray[np.float64]) -> bool:
        """Whether a fit to ``y`` with every pole pair but the ``j``-th undone finds it."""
        s = self.settings
        rest = inverse_fir([p for i, p in enumerate(poles) if i != j])
        a = decay_ar(signal.lfilter(rest, [1.0], y), self.fs, s)
        if a is None:
            return True
        mine = complex(np.log(poles[j])) * self.fs
        f_j = abs(mine) / (2.0 * math.pi)
        return any(abs(m.frequency / f_j - 1.0) <= s.min_spacing
                   for m, _ in resonances(a, self.fs, s))

    def _sync_modes(self) -> list[tuple[ChainMode, complex]]:
        """
        Give the strongest resonance of the impacts' average decay, if any.

        The segments are averaged aligned on D and one AR model is fitted (covariance
        method) to the average from :data:`SYNC_START_SECONDS` after D; its resonances are
        selected as the stream's are; the strongest light one is kept in
        :attr:`sync_ring` whatever the share of the decay it explains.
        """
        self.sync_ring = None
        if self.sync_count < SYNC_MIN_PASSAGES:
            return []
        s = self.settings
        # each segment shifted by D's fraction of a sample (in frequency), so that the
        # average keeps a ring near the Nyquist frequency (at 25.6 kHz a 9.8 kHz ring turns
        # 138 degrees in a sample: with D rounded, the analytic test's average lost it)
        nfft = 2 * (self._pre + self._post + 2 * SYNC_PAD)
        if self._sync_raw:
            segs = np.stack([seg for seg, _ in self._sync_raw])
            at = np.array([frac for _, frac in self._sync_raw])
            k = np.arange(nfft // 2 + 1)
            turn = np.exp(2j * np.pi * np.outer(at, k) / nfft)
            self._sync_spec.extend(np.fft.rfft(segs, nfft, axis=1) * turn)
            self._sync_raw.clear()
        avg = np.fft.irfft(np.mean(np.stack(self._sync_spec), axis=0), nfft)
        avg = avg[SYNC_PAD:SYNC_PAD + self._pre + self._post]
        decay = avg[self._pre + max(int(round(SYNC_START_SECONDS * self.fs)), 1):]
        order = s.order
        if decay.size < 3 * order or not np.any(decay):
            return []
        a = prediction_filter(decay[np.arange(decay.size - order)[:, None]
                                    + np.arange(order + 1)])
        if a is None:
            return []
        # lightly damped pairs only: the bearing's own ring dynamics gave broad ones in
        # the averages of flat sensors (1.9-3.6 kHz, damping 0.16-0.24, 28-31 dB, 25-60%
        # of the decay's energy)
        found = [mp for mp in resonances(a, self.fs, s) if mp[0].damping < BROAD_DAMPING]
        if not found:
            return []
        # the chain's ring must be most of what decays (the slow re-loading, a quadratic
        # trend, aside): in a flat sensor's average a light pair of 8.5 dB at 11.5 kHz
        # (the bearing's own dynamics) explained 2% of it, a 10 kHz mount (general model,
        # noise of a third of the impact) 68-92% where it moved the width 4-9%, 17% behind
        # a 2 mm spall whose own ring is strong (there 1% more than the flat sensor's)
        mode, pole = max(found, key=lambda mp: mp[0].peak_db)
        k = np.arange(decay.size)
        u = k / k.size
        basis = np.stack([(pole ** k).real, (pole ** k).imag, np.ones(k.size), u, u * u],
                         axis=1)
        c = np.linalg.lstsq(basis, decay, rcond=None)[0]
        ring = basis[:, :2] @ c[:2]
        share = float(np.sum(ring ** 2) / np.sum((decay - basis[:, 2:] @ c[2:]) ** 2))
        self.sync_ring = (mode, pole, share)
        return [(mode, pole)] if share >= SYNC_MIN_SHARE else []

    def _both_halves(self, pairs: list[tuple[ChainMode, complex]], y: npt.NDArray[np.float64]
                     ) -> list[tuple[ChainMode, complex]]:
        """
        Give the pairs that the decays of each half of ``y``, fitted apart, give again.

        Within :data:`WEAK_AGREEMENT`, at any peak height of at least :data:`WEAK_PEAK_DB`
        (a half may see a pair over the thresholds the whole fit missed).
        """
        s = self.settings
        half = y.size // 2
        fits = [decay_ar(part, self.fs, s) for part in (y[:half], y[half:])]
        if any(f is None for f in fits):
            return []
        each = [pole_pairs(f, self.fs, s) for f in fits]
        halves = [[m for m, _ in resonances(f, self.fs, s, pairs=p)
                   + resonances(f, self.fs, s, WEAK_PEAK_DB, p)] for f, p in zip(fits, each)]
        df, dz = WEAK_AGREEMENT

        def near(m: ChainMode, others: list[ChainMode]) -> list[ChainMode]:
            return [o for o in others if abs(o.frequency / m.frequency - 1.0) <= df
                    and abs(o.damping / m.damping - 1.0) <= dz]

        return [(mode, pole) for mode, pole in pairs if all(near(mode, h) for h in halves)]

    def _targets(self, modes: list[ChainMode], z_t: float) -> npt.NDArray[np.float64]:
        """Denominator placing each mode's poles at damping ``z_t`` (0: none)."""
        if z_t <= 0.0:
            return np.ones(1)
        targets = []
        for m in modes:
            w = 2.0 * math.pi * m.frequency
            targets.append(complex(np.exp(complex(-z_t * w, w * math.sqrt(1.0 - z_t ** 2))
                                          / self.fs)))
        return inverse_fir(targets)


#: where the decays of the stream give no resonance (noise of a third of the impact buries
#: a mount's ring after each impact), the average of the high-passed stream around the
#: impacts the detector found, aligned on their D, is fitted too: its noise falls as the
#: square root of their count while the chain's ring, the same after every impact, stays
#: (a 10 kHz mount of damping 0.05 the stream's fit missed: 9986 Hz, damping 0.048, 10.4 dB
#: from 634 passages). Such a ring is reported (``ringing``), not undone: the mount had
#: raised the impacts over the noise, and with it undone the detector found no passage in
#: that run (before: 634, 9.4% wide). Segments kept [1]
SYNC_PASSAGES = 256
#: least segments averaged before the average is fitted [1]
SYNC_MIN_PASSAGES = 64
#: the averaged decay is fitted from this long after D (the impact's own pulse) [s]
SYNC_START_SECONDS = 40e-6
#: least share of the averaged decay's energy (less a quadratic trend) the resonance's own
#: damped ring must explain (a least-squares fit of both) to be the chain's [1]
SYNC_MIN_SHARE = 0.4
#: samples kept past each end of a segment, for its shift by a fraction of a sample [1]
SYNC_PAD = 4
#: the average starts this long before D [s]
SYNC_PRE_SECONDS = 0.25e-3
#: while no resonance is undone, the average is fitted this often (and at each refit):
#: the next refit may be seconds away [s]
SYNC_CHECK_SECONDS = 1.0


#: damping ratios tried, in order, when the full inverse raises the noise too much [1]
_TARGETS = (0.1, 0.2, 0.35, 0.5)


class StreamResampler:
    """
    Streaming rational resampler (polyphase FIR), its delay compensated.

    Output sample ``k`` is the band-limited input at time ``k / fs_out`` from the first
    input sample; an output is given once the input reaches past it by the filter's
    half length.

    :param fs_in: input rate [Hz].
    :param fs_out: output rate [Hz].
    :param half_taps: filter half length in input samples at the lower of the two rates [1].
    """

    def __init__(self, fs_in: float, fs_out: float, half_taps: int = 16) -> None:
        if not (fs_in > 0.0 and fs_out > 0.0 and math.isfinite(fs_in) and math.isfinite(fs_out)):
            raise ValueError(f'rates must be positive numbers of Hz, got {fs_in!r}, {fs_out!r}')
        ratio = Fraction(fs_out / fs_in).limit_denominator(1000)
        self.up, self.down = ratio.numerator, ratio.denominator
        self.fs_in, self.fs_out = float(fs_in), float(fs_in) * self.up / self.down
        self.identity = self.up == self.down
        if not self.identity:
            m = max(self.up, self.down)
            n = 2 * half_taps * m + 1
            # cut-off just under the lower Nyquist frequency (as a fraction of up * fs_in / 2)
            self.taps = self.up * signal.firwin(n, 0.9 / m, window=('kaiser', 8.0))
            self._half = (n - 1) // 2        # delay at the up-sampled rate
        self.reset()

    def reset(self) -> None:
        """Start a new stream."""
        self._buf = np.zeros(0)   # input samples from index _buf0
        self._buf0 = 0
        self._next = 0            # next output index

    def process(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """
        Resample the next input samples.

        :param x: samples [any unit], consecutive with the previous call.
        :returns: the outputs they complete (the input itself when the rates are equal).
        """
        x = np.asarray(x, dtype=np.float64)
        if self.identity:
            return x
        self._buf = np.concatenate([self._buf, x])
        up, down, h = self.up, self.down, self._half
        n_in = self._buf0 + self._buf.size
        # output k is at up-sampled index k down; it needs inputs up to (k down + h) / up
        last = (n_in * up - 1 - h) // down
        if last < self._next:
            return np.zeros(0)
        out = kernels.resample(self._buf, self._buf0, self.taps, up, down, h, self._next,
                               last + 1)
        self._next = last + 1
        # keep the inputs the next output still needs
        keep_from = max(((self._next * down + h) - (self.taps.size - 1)) // up - 1, 0)
        if keep_from > self._buf0:
            self._buf = self._buf[keep_from - self._buf0:]
            self._buf0 = keep_from
        return out
