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

"""The measurement chain (simulation) and its blind equaliser (detection), issue 12."""

import cmath
from dataclasses import replace
import math

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy import signal
from spall_estimator.detection import equaliser as equaliser_module
from spall_estimator.detection import kernels
from spall_estimator.detection.detector import flight_ring
from spall_estimator.detection.equaliser import ar_spectrum_db, pole_pairs, WEAK_PEAK_DB
from spall_estimator.detection.equaliser import BlindEqualiser, decay_ar, resonances
from spall_estimator.detection.equaliser import EqualiserSettings, StreamResampler
from spall_estimator.detection.equaliser import machine_tones, remove_tones, SYNC_MIN_SHARE
from spall_estimator.estimation import estimator as estimator_module
from spall_estimator.estimation.estimator import CROSS_SNR
from spall_estimator.estimation.estimator import FLAG_CHAIN, FLAG_DISAGREE, FLAG_SCATTER
from spall_estimator.estimation.estimator import RING_SHARE, SCATTER_RATIO, SWITCH_PASSAGES
from spall_estimator.estimation.estimator import SpallEstimator
from spall_estimator.estimation.estimator import timing_model
from spall_estimator.physics.bearing import Bearing
from spall_estimator.simulation.chain import Mode, ModeFilter, SpeedSchedule, through_modes
from spall_estimator.simulation.chain import Tones
from spall_estimator.simulation.chain import warmed
from spall_estimator.simulation.phenomenological import passage_signal
from spall_estimator.simulation.sensor import sensor_options, SensorOptions
from spall_estimator.simulation.simulator import BearingSimulator

B = Bearing()
F = B.inner_mass * B.gravity
FS = 51200.0


ON = EqualiserSettings(enabled=True)


def feed_estimator(x, fs, hz=20.0, speeds=None, bearing=B, window_passes=10_000,
                   equaliser=ON):
    est = SpallEstimator(bearing, fs, bearing.inner_ring_weight, window_passes=window_passes,
                         equaliser=equaliser)
    for j, k in enumerate(range(0, x.size - 1023, 1024)):
        est.process(x[k:k + 1024], k / fs, hz if speeds is None else speeds[j])
    return est


def feed(x, fs, hz=20.0, speeds=None, equaliser=ON):
    return feed_estimator(x, fs, hz, speeds, equaliser=equaliser).estimate()


def test_pole_pairs_are_the_model_s_poles_and_the_thresholds_split_them():
    # an AR model made of two analogue modes' sampled poles: each pair gives back its
    # mode's natural frequency and damping, and its peak is the AR spectrum's at the damped
    # frequency over the median of that spectrum from 0 to fs/2; the strong pair (3 kHz,
    # 0.03) passes min_peak_db, the weak one (14 kHz, 0.1, 3.9 dB) only the weak selection
    modes = ((3000.0, 0.03), (14000.0, 0.1))
    poles = [cmath.exp(2 * math.pi * f * complex(-z, math.sqrt(1 - z * z)) / FS)
             for f, z in modes]
    a = np.real(np.poly(poles + [p.conjugate() for p in poles]))
    pairs = sorted(pole_pairs(a, FS, ON), key=lambda mp: mp[0].frequency)
    assert_allclose([m.frequency for m, _ in pairs], [f for f, _ in modes], rtol=1e-9)
    assert_allclose([m.damping for m, _ in pairs], [z for _, z in modes], rtol=1e-9)
    median = np.median(ar_spectrum_db(a, FS, np.linspace(0.0, FS / 2, 1025)))
    for (m, p), (f, z) in zip(pairs, modes):
        expected = ar_spectrum_db(a, FS, [f * math.sqrt(1 - z * z)])[0] - median
        assert_allclose(m.peak_db, expected, atol=1e-9)
    strong, weak = pairs
    assert strong[0].peak_db >= ON.min_peak_db > weak[0].peak_db >= WEAK_PEAK_DB
    assert resonances(a, FS, ON) == resonances(a, FS, ON, pairs=pairs) == [strong]
    assert resonances(a, FS, ON, WEAK_PEAK_DB, pairs) == [weak]


def test_decay_fit_recovers_two_modes_exactly():
    # impacts every 10 ms ringing in two analytic modes (3 and 9 kHz): the free decays are
    # an AR(4) process, so the fitted poles are the analytic ones
    n = int(0.3 * FS)
    t = np.arange(n) / FS
    x = np.zeros(n)
    for t0 in np.arange(0.002, 0.29, 0.01):
        u = t - t0
        on = u >= 0
        for f, z, amp in ((3000.0, 0.03, 1.0), (9000.0, 0.05, 0.6)):
            w = 2 * math.pi * f
            x[on] += amp * np.exp(-z * w * u[on]) * np.sin(w * math.sqrt(1 - z * z) * u[on])
    s = EqualiserSettings(order=4, segment_seconds=4e-3)
    a = decay_ar(x, FS, s)
    found = sorted((m for m, _ in resonances(a, FS, s)), key=lambda m: m.frequency)
    assert_allclose([m.frequency for m in found], [3000.0, 9000.0], rtol=1e-3)
    assert_allclose([m.damping for m in found], [0.03, 0.05], rtol=0.01)


def filter_mode(mode, fs=FS):
    """Natural frequency [Hz] and damping ratio [1] of a ModeFilter's digital pole pair."""
    a = ModeFilter(fs, mode).a
    s = complex(np.log(next(p for p in np.roots(a) if p.imag > 0))) * fs
    return abs(s) / (2 * math.pi), -s.real / abs(s)


@pytest.mark.parametrize('fs, mode', [(25600.0, Mode(8000.0, 0.02)),
                                      (25600.0, Mode(3000.0, 0.2, 0.5)),
                                      (51200.0, Mode(20000.0, 0.05)),
                                      (51200.0, Mode(12000.0, 0.2)),
                                      (51200.0, Mode(8000.0, 0.05, 0.5))])
def test_mode_filter_has_the_analogue_modes_poles_and_response(fs, mode):
    # the digital poles are the analogue mode's sampled, exp(s / fs), at any rate; the
    # response follows the analogue stage 1 - g s^2 / (s^2 + 2 zeta w s + w^2) where it
    # counts (a bilinear transform prewarped at the mode gave damping 0.0094 for the
    # first and 0.013 for the third, the response up to 24 dB off)
    assert_allclose(filter_mode(mode, fs), (mode.frequency, mode.damping), rtol=1e-9)
    stage = ModeFilter(fs, mode)
    f = np.linspace(10.0, 0.45 * fs, 4000)
    analogue = analogue_stage(mode, f)
    h = signal.freqz(stage.b, stage.a, worN=f, fs=fs)[1]
    assert_allclose(h[0], 1.0, atol=1e-4)
    k = np.argmin(np.abs(f - mode.frequency))
    assert_allclose(abs(h[k]), abs(analogue[k]), rtol=0.01)
    counts = np.abs(analogue) > 0.3
    assert np.abs(20 * np.log10(np.abs(h[counts] / analogue[counts]))).max() < 2.6


def analogue_stage(mode, f):
    """Response of the analogue stage (1 - g) + g T(s) of a mode at ``f`` [Hz]."""
    s = 2j * np.pi * np.asarray(f)
    w = 2 * np.pi * mode.frequency
    return 1.0 - mode.gain * s ** 2 / (s ** 2 + 2 * mode.damping * w * s + w * w)


def transfer(x, y, fs, f):
    """Measured transfer function from ``x`` to ``y`` at ``f`` [Hz] (Welch, H1)."""
    fw, pxy = signal.csd(x, y, fs=fs, nperseg=2048)
    pxx = signal.welch(x, fs=fs, nperseg=2048)[1]
    return np.interp(f, fw, (pxy / pxx).real) + 1j * np.interp(f, fw, (pxy / pxx).imag)


def test_through_modes_is_the_analogue_chain_where_a_stage_at_the_rate_is_not():
    # a 2 kHz mode of damping 0.2 behind a 25.6 kHz DAQ: applied at four times the rate,
    # the chain's response is the analogue stage's within 0.3 dB and 0.05 rad up to 0.4
    # of the rate; one stage at the rate itself matches it only at zero frequency and at
    # the mode, and falls 4 dB under it by 10 kHz (where the equaliser's roll-off
    # correction, which assumes the analogue mode, would then be judged wrongly)
    fs = 25600.0
    mode = Mode(2000.0, 0.2)
    x = np.random.default_rng(5).normal(size=int(4.0 * fs))
    f = np.linspace(200.0, 0.4 * fs, 200)
    h = transfer(x, through_modes(x, fs, [mode]), fs, f)
    ref = analogue_stage(mode, f)
    assert np.abs(20 * np.log10(np.abs(h / ref))).max() < 0.3
    assert np.abs(np.angle(h / ref)).max() < 0.05
    h_rate = transfer(x, ModeFilter(fs, mode).process(x), fs, f)
    band = (f > 5000.0) & (f < 10000.0)
    assert 20 * np.log10(np.abs(h_rate[band] / ref[band])).min() < -3.0
    # a mode above the Nyquist frequency still shapes the band below it
    h_high = transfer(x, through_modes(x, fs, [Mode(20000.0, 0.05)]), fs, f)
    assert_allclose(np.abs(h_high), np.abs(analogue_stage(Mode(20000.0, 0.05), f)),
                    rtol=0.03)


@pytest.mark.parametrize('fs, mode', [(25600.0, Mode(8000.0, 0.05)),
                                      (25600.0, Mode(2000.0, 0.2)),
                                      (51200.0, Mode(12000.0, 0.02))])
def test_behind_an_analogue_mode_the_equaliser_gives_the_impacts_spectrum_back(fs, mode):
    # impulses (impacts) through an analogue mode: the inverse of the fitted poles alone
    # leaves the mode's roll-off towards the Nyquist frequency (an 8 kHz mode at
    # 25.6 kHz: -6 dB at 10 kHz), which blunts each impact; with the roll-off restored
    # the output's spectrum is the impulses' within 1 dB from 500 Hz to 0.4 of the rate
    # (the correction raises the spread between the impacts by under 10%)
    # (on a slow swell, as the ring's motion between impacts); the spectra compared at
    # the impulses' harmonics, over a whole number of periods
    n = int(1.0 * fs)
    period = int(fs / 73.0)
    x = 0.2 * np.sin(2 * np.pi * fs / period / 2 * np.arange(n) / fs)
    x[300::period] -= 1.0
    y = through_modes(x, fs, [mode])
    start, count = int(0.1 * fs), 60
    f = np.arange(1, period // 2) * fs / period
    band = (f >= 500.0) & (f <= 0.4 * fs)
    ref = np.fft.rfft(x[start:start + count * period])[count::count][:f.size]
    gains = {}
    for rolloff in (True, False):
        eq = BlindEqualiser(fs, EqualiserSettings(enabled=True, rolloff=rolloff))
        out = np.concatenate([eq.process(y[k:k + 1024]) for k in range(0, n, 1024)])
        assert_allclose([(m.frequency, m.damping) for m in eq.modes],
                        [(mode.frequency, mode.damping)], rtol=0.02)
        spec = np.fft.rfft(out[start:start + count * period])[count::count][:f.size]
        gains[rolloff] = 20 * np.log10(np.abs(spec[band] / ref[band]))
    assert np.abs(gains[True]).max() < 1.0
    if mode.frequency == 8000.0:
        assert gains[False][-1] < -4.0


def test_decay_fit_ends_each_decay_where_the_next_excitation_begins():
    # each passage excites a 5 kHz, 0.05 mode three times: a pulse (the de-stress), 1.2 ms
    # later the impact, 0.3 ms after it a bounce 1.6 times as strong; a decay fitted
    # across the next excitation grows (fitted so: 5027 Hz, damping 0.055), so each ends
    # where the next begins
    n = int(0.5 * FS)
    x = np.zeros(n)
    for k in range(300, n - 200, 700):
        x[k - 62] += 0.8
        x[k] -= 1.0
        x[k + 15] -= 1.6
    y = ModeFilter(FS, Mode(5000.0, 0.05)).process(x)
    a = decay_ar(y, FS, ON)
    found = resonances(a, FS, ON)
    assert len(found) == 1
    # the filter's own pole (the mode's exactly)
    assert_allclose((found[0][0].frequency, found[0][0].damping),
                    filter_mode(Mode(5000.0, 0.05)), rtol=1e-3)


def test_a_heavily_damped_housing_mode_is_identified():
    # damping 0.2 at 3 kHz: the decay lasts about 0.3 ms, yet it is a resonance of the
    # chain, found and cancelled. Its AR peak stands under BROAD_PEAK_DB, which a flat
    # sensor's broad pole pairs reach, so the peak alone does not take it; the decays of
    # either half of the stream, fitted apart, give it again, so it is taken. A noise
    # floor 1e-5 of the peak, as any sensor has: without it the response is exactly two
    # poles, the order-10 fit rank-deficient, and its spare coefficients (so the peak) the
    # machine's rounding (17.5 dB on one machine, 23.2 dB with a 19.6 kHz pair on another)
    n = int(0.5 * FS)
    x = np.zeros(n)
    x[300::700] = -1.0
    y = ModeFilter(FS, Mode(3000.0, 0.2)).process(x)
    y = y + np.random.default_rng(0).normal(0.0, 1e-5 * np.abs(y).max(), n)
    a = decay_ar(y, FS, ON)
    assert not any(abs(m.frequency / 3000.0 - 1.0) < 0.1 for m, _ in resonances(a, FS, ON))
    eq = BlindEqualiser(FS, EqualiserSettings(enabled=True, fit_seconds=0.25))
    out = np.concatenate([eq.process(y[k:k + 1000]) for k in range(0, n, 1000)])
    strongest = max(eq.modes, key=lambda m: m.peak_db)
    assert_allclose((strongest.frequency, strongest.damping), (3000.0, 0.2), rtol=1e-3)
    assert eq.target == 0.0
    # the impulses come back: each within a sample of where it was struck (the mode's
    # numerator, which the inverse of its poles leaves, spreads it over two samples)
    k = np.arange(300 + 700 * 20, n - 10, 700)
    assert np.all(np.abs(np.argmin(out[k[:, None] + np.arange(-3, 4)], axis=1) - 3) <= 1)


def test_a_weak_mode_both_halves_confirm_is_undone():
    # a 12 kHz mount of damping 0.05 behind a 2 mm spall at 40 rps: its AR peak, about
    # 6 dB, is under min_peak_db, so the peak alone would leave it, and its ring delays
    # each impact's apparent time by a quarter period (the width read 4.6% wide, no flag);
    # the decays of both halves of the fit's stream give it again, so it is undone
    x = BearingSimulator(B, 2e-3, 40.0, F).read(int(2.0 * FS))
    e = feed(through_modes(x, FS, [Mode(12000.0, 0.05)]), FS, hz=40.0)
    assert len(e.chain_modes) == 1
    mode = e.chain_modes[0]
    assert_allclose((mode.frequency, mode.damping), (12000.0, 0.05), rtol=0.005)
    assert mode.peak_db < ON.min_peak_db
    assert_allclose(e.width, feed(x, FS, hz=40.0).width, rtol=0.005)
    assert not e.flags


def test_a_mode_hidden_behind_a_stronger_lower_one_is_undone_too():
    # a housing of 3 and 9 kHz (damping 0.05 each) sampled at 25.6 kHz behind a 3 mm spall
    # at 20 rps: the first fit gives the 9 kHz pair exactly but under 1 dB over its
    # spectrum's median, behind the 3 kHz mode; left in, its ring took a bounce after
    # the impact for A and D (the width read 72% short, no flag). Once the 3 kHz mode is
    # undone the refit gives it again, both halves of the stream agree, and it is undone
    fs = 25600.0
    x = BearingSimulator(B, 3e-3, 20.0, F, sample_rate=fs).read(int(2.0 * fs))
    y = through_modes(x, fs, [Mode(3000.0, 0.05), Mode(9000.0, 0.05)])
    e = feed(y, fs)
    assert len(e.chain_modes) == 2
    assert_allclose([(m.frequency, m.damping) for m in e.chain_modes],
                    [(3000.0, 0.05), (9000.0, 0.05)], rtol=0.06)
    assert_allclose(e.width, 3e-3, rtol=0.03)
    assert_allclose(e.width, feed(x, fs).width, rtol=0.01)


def test_equaliser_recovers_a_known_mode_and_undoes_it():
    # an impulse train (impacts) through a 5 kHz mode of damping 0.03: the equaliser finds
    # the mode from the stream alone and its output is the impulse train again
    n = int(0.5 * FS)
    x = np.zeros(n)
    x[200::700] = -1.0
    y = ModeFilter(FS, Mode(5000.0, 0.03)).process(x)
    eq = BlindEqualiser(FS, EqualiserSettings(enabled=True, fit_seconds=0.25))
    out = np.concatenate([eq.process(y[k:k + 1000]) for k in range(0, n, 1000)])
    # every sample but the last (the Wiener stage's half length) is out, in place
    assert out.size == n - eq.delay
    assert_allclose(eq.delay, 1.25e-3 * FS, atol=1)
    assert len(eq.modes) >= 1
    strongest = max(eq.modes, key=lambda m: m.peak_db)
    assert_allclose(strongest.frequency, 5000.0, rtol=0.02)
    assert_allclose(strongest.damping, 0.03, atol=0.015)
    # the ringing is gone: 0.2-1 ms after each impact the raw signal still rings at
    # several percent of the impact, the equalised one at a small fraction of that
    tail = np.concatenate([np.arange(k + 10, k + 50) for k in range(200 + 700 * 20, n - 60, 700)])
    assert np.abs(out[tail]).max() < 0.2 * np.abs(y[tail]).max()


@pytest.mark.parametrize('mode', [Mode(10000.0, 0.05), None])
def test_a_ring_buried_in_noise_shows_in_the_impacts_average(mode):
    # unit impacts every 701 samples through a 10 kHz mount of damping 0.05, in white
    # noise of 0.22 of the ring's peak: the stream's decays show no resonance, the average
    # of 256 segments aligned on the impacts shows the mount (noise / 16), which marks
    # the chain as not undone; without the mount the average shows nothing
    n = int(6.0 * FS)
    x = np.zeros(n)
    at = np.arange(200, n - 200, 701)
    x[at] = -1.0
    y = ModeFilter(FS, mode).process(x) if mode else x
    y = y + np.random.default_rng(3).normal(0.0, 0.22 * np.abs(y).max(), n)
    eq = BlindEqualiser(FS, ON)
    for k in range(0, n, 12800):
        eq.process(y[k:k + 12800])
        # the detector reports an impact once the samples after it have arrived
        eq.add_impacts(at[(at >= k - 200) & (at < k + 12800 - 200)])
    assert eq.modes == ()
    assert eq.sync_count == 256
    if mode is None:
        assert eq.ringing == () and eq.undone
        return
    assert len(eq.ringing) == 1 and not eq.undone
    assert_allclose(eq.ringing[0].frequency, 10000.0, rtol=0.01)
    assert_allclose(eq.ringing[0].damping, 0.05, rtol=0.1)


def impact_train(n, period, mode):
    """Return unit impacts every ``period`` samples (exactly periodic) through a mode."""
    x = np.zeros(n)
    x[200::period] = -1.0
    return ModeFilter(FS, mode).process(x)


def test_machine_tones_are_told_from_the_impacts_own_lines():
    # impacts exactly periodic at 72.0 Hz (their spectrum: lines on its harmonics only,
    # as the general model's) through a 10 kHz mount, and a gear mesh of 37 x 20 Hz with
    # two harmonics, 2220 Hz only 12 Hz from the 31st ball-pass harmonic: the three mesh
    # lines are found to a hundredth of a bin, none of the impacts' lines
    n = int(0.5 * FS)
    fs_bin = FS / n
    y = impact_train(n, 711, Mode(10000.0, 0.05))   # 51200 / 711 = 72.01 Hz
    t = np.arange(n) / FS
    mesh = (740.0, 1480.0, 2220.0)
    for f, amp in zip(mesh, (0.02, 0.01, 0.005)):
        y = y + amp * np.sin(2 * math.pi * f * t + 1.0)
    found = machine_tones(y, FS, FS / 711, 20.0, 50.0, (500.0, 0.4 * FS))
    assert_allclose(found, mesh, atol=0.01 * fs_bin)
    # without the ball-pass frequency nothing is taken (the lines could be the impacts')
    assert machine_tones(y, FS, None, 20.0, 50.0, (500.0, 0.4 * FS)).size == 0
    # impacts that alternate in strength make lines half-way between the harmonics, at
    # 36 Hz + k 72 Hz: not steady (they sound at the impacts, not between them), not taken
    x = np.zeros(n)
    x[200::711] = -1.0
    x[200 + 711::1422] = -0.6
    uneven = ModeFilter(FS, Mode(10000.0, 0.05)).process(x)
    assert machine_tones(uneven, FS, FS / 711, 20.0, 50.0, (500.0, 0.4 * FS)).size == 0
    # the impact train alone has no tones
    assert machine_tones(y - sum(a * np.sin(2 * math.pi * f * t + 1.0) for f, a in
                                 zip(mesh, (0.02, 0.01, 0.005))),
                         FS, FS / 711, 20.0, 50.0, (500.0, 0.4 * FS)).size == 0


def test_a_pwm_carrier_beside_a_high_harmonic_is_a_tone():
    # a motor drive's PWM carrier at 8 kHz with sidebands at +-160 and +-320 Hz beside
    # impacts exactly periodic at 72.01 Hz: the carrier lies 7.1 Hz (3.5 bins) from the
    # 111th harmonic, 0.09% of its frequency. Each of the five lines is found, steady where
    # the impacts' lines are not; none of the impacts' lines is
    n = int(0.5 * FS)
    fs_bin = FS / n
    y = impact_train(n, 711, Mode(10000.0, 0.05))
    t = np.arange(n) / FS
    pwm = ((8000.0, 0.05), (7840.0, 0.02), (8160.0, 0.02), (7680.0, 0.01), (8320.0, 0.01))
    for f, amp in pwm:
        y = y + amp * np.sin(2 * math.pi * f * t + f / 1000.0)
    found = machine_tones(y, FS, FS / 711, 20.0, 50.0, (500.0, 0.4 * FS))
    assert_allclose(found, sorted(f for f, _ in pwm), atol=0.01 * fs_bin)


@pytest.mark.parametrize('carrier, share, lines', [
    (8000.0, 1.0, [7680.0, 7840.0, 8000.0, 8160.0, 8320.0]),
    # above the modes' band (0.4 of the rate), within the DAQ's (0.45); 22320 Hz lies on
    # the 310th ball-pass harmonic and is left as the impacts' own
    (22000.0, 0.3, [21680.0, 21840.0, 22000.0, 22160.0])])
def test_a_pwm_carrier_leaves_the_width(carrier, share, lines):
    # the general model's 2 mm spall with a PWM carrier and its sidebands (a 4-pole-pair
    # motor on the shaft: +-2 and +-4 times 80 Hz), the carrier a share of the stream's
    # highest sample: the equaliser names the lines as tones (not a mode) and takes them
    # out of the stream, and the width is that of the stream without them, within 0.2%
    # (before 2026-12-23 the 8 kHz carrier fitted as a mode and no passage was found;
    # before 2026-12-24 the 22 kHz one was not looked for: half the passages, flagged)
    fs = 51200.0
    x = BearingSimulator(B, 2e-3, 20.0, F, sample_rate=fs).read(int(2.0 * fs))
    t = np.arange(x.size) / fs
    peak = share * float(np.abs(x).max())
    drive = sum(a * np.cos(2 * math.pi * (carrier + k * 80.0) * t + k)
                for k, a in ((0, 1.0), (2, 0.5), (-2, 0.5), (4, 0.2), (-4, 0.2)))
    clean = feed_estimator(x, fs)
    est = feed_estimator(x + peak * drive, fs)
    e = est.estimate()
    assert_allclose(est._equaliser.tones, lines, atol=1.0)
    assert e.chain_modes == ()
    assert e.n_passes >= 0.9 * clean.estimate().n_passes
    assert_allclose(e.width, clean.estimate().width, rtol=2e-3)
    assert_allclose(e.width, 2e-3, rtol=0.01)


def test_a_tone_is_subtracted_and_its_neighbours_kept():
    # a tone between bins beside a line ten bins away, three times as strong (an impact
    # harmonic): the tone goes, the neighbour stays to a hundredth of the tone (a plain
    # least-squares fit would take 3% of the neighbour with it, by the sinc's sidelobes)
    n = 20000
    t = np.arange(n) / FS
    bin_hz = FS / n
    neighbour = 3.0 * np.cos(2 * math.pi * (1000.0 + 10 * bin_hz) * t)
    tone = 1.0 * np.sin(2 * math.pi * (1000.0 + 0.3 * bin_hz) * t + 0.4)
    out = remove_tones(neighbour + tone, FS, [1000.0 + 0.1 * bin_hz])
    assert_allclose(out, neighbour, atol=1e-2)


def test_gear_tones_do_not_fit_as_modes():
    # the impact train through a 10 kHz mount with a gear mesh far stronger than the
    # decays' tails, and a 24-bit DAQ's noise floor (1e-4 of the ringing's peak): the
    # equaliser finds the mount alone and names the tones; without the tone removal the
    # tones and the floor fit as a mode (1.8 kHz, damping 0.1, 53 dB; as the gear mesh
    # of the general model's chain grid did: 2.1-4.3 kHz)
    n = int(1.0 * FS)
    y = impact_train(n, 711, Mode(10000.0, 0.05))
    y = y + np.random.default_rng(3).normal(0.0, 1e-4 * np.abs(y).max(), n)
    t = np.arange(n) / FS
    for f, amp in ((740.0, 0.02), (1480.0, 0.01), (2220.0, 0.005)):
        y = y + amp * np.sin(2 * math.pi * f * t + 1.0)
    for tone_db, expect_tones in ((20.0, True), (0.0, False)):
        eq = BlindEqualiser(FS, EqualiserSettings(fit_seconds=0.5, tone_db=tone_db))
        for k in range(0, n, 1024):
            eq.process(y[k:k + 1024], FS / 711)
        freqs = sorted(m.frequency for m in eq.modes)
        if expect_tones:
            assert len(freqs) == 1
            assert_allclose(freqs[0], filter_mode(Mode(10000.0, 0.05))[0], rtol=0.01)
            assert_allclose(eq.tones, (740.0, 1480.0, 2220.0), atol=0.5)
        else:
            assert eq.tones.size == 0
            assert any(f < 5000.0 for f in freqs)


def test_in_noise_the_inverse_is_followed_by_a_wiener_gain():
    # impacts through a 3 kHz, 0.05 mode and white noise after it (a fifth of the chain's
    # impact peak): the full inverse raises the noise many times, so a Wiener gain
    # follows it. The impacts come back where the chain's own zeros put them (its
    # numerator peaks one sample after the strike), and stand four times higher over the
    # noise than with the poles moved instead, which also delays them
    n = int(1.0 * FS)
    x = np.zeros(n)
    x[200::700] = -1.0
    chain = ModeFilter(FS, Mode(3000.0, 0.05))
    y = chain.process(x) + np.random.default_rng(1).normal(0.0, 0.01, n)
    at = int(np.argmax(np.abs(chain.b)))
    hits = np.arange(200 + 700 * 30, n - 200, 700)
    for wiener in (True, False):
        eq = BlindEqualiser(FS, EqualiserSettings(fit_seconds=0.5, wiener=wiener))
        out = np.concatenate([eq.process(y[k:k + 1000]) for k in range(0, n, 1000)])
        assert_allclose(max(eq.modes, key=lambda m: m.peak_db).frequency, 3000.0, rtol=0.02)
        assert (eq.wiener.size > 1) == wiener
        late = np.argmin(out[hits[:, None] + np.arange(0, 6)], axis=1) - at
        noise = 1.4826 * np.median(np.abs(out[hits[0] + 300:] - np.median(out)))
        contrast = -float(np.median(out[hits])) / noise
        if wiener:
            assert np.mean(late == 0) > 0.7 and np.all(np.abs(late) <= 1)
            assert contrast > 12.0
        else:
            assert np.all(late >= 2)
            assert contrast < 6.0


def _a_to_d_through_an_8khz_mode(noise_std):
    """Give the equaliser's A-to-D time [samples] of passages timed 40 apart, and it."""
    n = int(2.0 * FS)
    k = np.arange(-30, 31)
    starts = np.arange(300, n - 300, 700)
    x = np.zeros(n)
    for s0 in starts:
        x[s0 + k] += np.exp(-0.5 * (k / 5.0) ** 2)
        x[s0 + 40] -= 3.0
    y = ModeFilter(FS, Mode(8000.0, 0.05)).process(x) \
        + np.random.default_rng(1).normal(0.0, noise_std, n)
    eq = BlindEqualiser(FS, EqualiserSettings(fit_seconds=0.5))
    out = np.concatenate([eq.process(y[i:i + 1024]) for i in range(0, n, 1024)])
    assert_allclose(eq.modes[0].frequency, 8000.0, rtol=0.005)
    hits = starts[(starts > 0.6 * FS) & (starts + 100 < out.size)]
    seg = np.mean([out[h - 100:h + 100] for h in hits], axis=0)
    top = 90 + int(np.argmax(seg[90:110]))
    c = np.polyfit(np.arange(-4, 5), seg[top - 4:top + 5], 2)
    d = 135 + int(np.argmin(seg[135:146]))
    a, b, c3 = seg[d - 1:d + 2]
    return d + 0.5 * (a - c3) / (a - 2 * b + c3) - (top - c[1] / (2 * c[0])), eq


def test_poles_moved_for_weak_impacts_leave_the_a_to_d_time(monkeypatch):
    # passages of a smooth de-stress top (a Gaussian of 5 samples) and a one-sample impact
    # 40 samples after it, through an 8 kHz mode of damping 0.05, white noise after it:
    # the full inverse raises the noise too much, so the poles are moved (to a damping of
    # 0.1). Applied causally (the impacts stand clear of the noise) the resonance they
    # leave leads the top by its group delay at low frequencies, -sum(k d_k) / sum(d_k)
    # (-0.78 samples), and delays the impact's extreme (0.45 samples): the A-to-D time
    # 1.27 samples (25 us) long. Where the impacts are weak (or with WEAK_CONTRAST out of
    # reach) the moved poles are applied by their gain alone, zero phase: 40 samples
    a_to_d, eq = _a_to_d_through_an_8khz_mode(0.02)
    assert eq.target > 0.0 and eq.den.size == 3 and eq.moved.size == 1
    lead = -float(np.dot(np.arange(3), eq.den) / eq.den.sum())
    assert_allclose(lead, -0.78, atol=0.02)
    assert 40.0 - lead + 0.3 < a_to_d < 40.0 - lead + 0.6
    for noise_std in (0.02, 0.3):
        if noise_std == 0.02:
            monkeypatch.setattr(equaliser_module, 'WEAK_CONTRAST', math.inf)
        a_to_d, eq = _a_to_d_through_an_8khz_mode(noise_std)
        assert eq.target > 0.0 and eq.den.size == 1 and eq.moved.size == 3
        assert_allclose(a_to_d, 40.0, atol=0.1)
        monkeypatch.undo()


def test_equaliser_output_does_not_depend_on_frame_cuts():
    x = BearingSimulator(B, 2e-3, 20.0, F, sensor=SensorOptions(modes=(Mode(5000.0, 0.05),))
                         ).read(int(0.6 * FS))
    a, b = BlindEqualiser(FS, ON), BlindEqualiser(FS, ON)
    out_a = np.concatenate([a.process(x[k:k + 1024]) for k in range(0, x.size, 1024)])
    out_b = np.concatenate([b.process(x[k:k + 777]) for k in range(0, x.size, 777)])
    assert_allclose(out_a, out_b, atol=1e-9)


def test_flat_stream_finds_no_resonance():
    x = BearingSimulator(B, 2e-3, 20.0, F).read(int(0.5 * FS))
    from scipy import signal
    y = signal.sosfilt(signal.butter(2, 500.0, 'highpass', fs=FS, output='sos'), x)
    assert resonances(decay_ar(y[500:], FS, ON), FS, ON) == []


@pytest.mark.parametrize('fs_in', [25600.0, 102400.0, 20000.0])
def test_resampler_is_band_limited_and_exactly_timed(fs_in):
    r = StreamResampler(fs_in, 51200.0)
    t = np.arange(int(0.05 * fs_in)) / fs_in
    x = np.sin(2 * np.pi * 3000.0 * t)
    out = np.concatenate([r.process(x[k:k + 333]) for k in range(0, x.size, 333)])
    tk = np.arange(out.size) / r.fs_out
    assert_allclose(out[100:], np.sin(2 * np.pi * 3000.0 * tk[100:]), atol=1e-3)


@pytest.mark.parametrize('modes', [(Mode(5000.0, 0.05),),
                                   (Mode(3000.0, 0.05), Mode(9000.0, 0.05))],
                         ids=['housing_5k', 'two_modes'])
def test_resonant_housing_estimates_a_2mm_spall(modes):
    # without the equaliser the 5 kHz housing gave no estimate (-75%, below the bound)
    x = BearingSimulator(B, 2e-3, 20.0, F, sensor=SensorOptions(modes=modes)).read(int(1.5 * FS))
    e = feed(x, FS)
    assert e.n_passes >= 60
    assert_allclose(e.width, 2e-3, rtol=0.05)
    assert FLAG_CHAIN not in e.flags


def test_a_dominant_mode_is_cancelled_alone():
    # a lightly damped 2 kHz mount at 40 rps rings through the whole ball-pass period; the
    # decay fit of the first pass also gave a pole pair near 10 kHz (damping 0.1) that is
    # not in the chain, and cancelling it took 14% off the width: refitted after the
    # strongest mode is cancelled (deflation), only the chain's mode is found
    # (the mount applied to the sampled signal, as the evaluation's chain grid does)
    x = BearingSimulator(B, 1.5e-3, 40.0, F).read(int(1.5 * FS))
    e = feed(through_modes(x, FS, [Mode(2000.0, 0.02)]), FS, hz=40.0)
    assert [round(m.frequency / 100.0) for m in e.chain_modes] == [20]
    assert_allclose(e.chain_modes[0].damping, 0.02, rtol=0.1)
    assert_allclose(e.width, 1.5e-3, rtol=0.05)


def test_a_25600_hz_daq_through_a_housing():
    fs = 25600.0
    x = BearingSimulator(B, 2e-3, 20.0, F, sample_rate=fs,
                         sensor=SensorOptions(modes=(Mode(5000.0, 0.05),))).read(int(1.5 * fs))
    e = feed(x, fs)
    assert_allclose(e.width, 2e-3, rtol=0.05)
    assert 'low_sample_rate' not in e.flags


def test_a_chain_that_cannot_be_undone_is_flagged():
    # a heavily damped 2 kHz mode low-passes the impacts: nothing rings to identify, the
    # impacts reach the detector smeared (sharpness about 0.4) and the width would be
    # about 30% low; the estimate says so
    tm = timing_model(B, 20.0, F)
    tad = float(np.interp(2e-3, tm.widths, tm.tti_ad))
    x, _ = passage_signal(FS, 2.0, 1.0 / B.ball_pass_frequency_outer(20.0), tad,
                          modes=(Mode(2000.0, 0.2),))
    e = feed(x, FS)
    assert FLAG_CHAIN in e.flags
    clean, _ = passage_signal(FS, 2.0, 1.0 / B.ball_pass_frequency_outer(20.0), tad)
    e = feed(clean, FS)
    assert FLAG_CHAIN not in e.flags
    assert_allclose(e.width, 2e-3, rtol=0.02)


def test_flight_ring_measures_the_ring_before_an_impact_taken_a_cycle_late():
    # a 5120 Hz ring (10 samples a cycle at 51.2 kHz) of damping 0.05 whose second negative
    # lobe was taken for D: one cycle before it the ring's first lobe is exp(zeta wn T)
    # times as deep (analytic); 128 passages in noise of 0.3 D's depth average it out
    zeta, wd = 0.05, 2.0 * math.pi * 5120.0
    wn = wd / math.sqrt(1.0 - zeta ** 2)
    n, start = 120, 109                      # D is sample 119, the ring starts at 109
    t = (np.arange(n) - start) / FS
    ring = np.where(t >= 0.0, -np.exp(-zeta * wn * t) * np.cos(wd * t), 0.0)
    rng = np.random.default_rng(3)
    depth_d = math.exp(-zeta * wn / 5120.0)
    shapes = [ring + rng.normal(0.0, 0.3 * depth_d, n) for _ in range(128)]
    assert_allclose(flight_ring(shapes, FS, 60 / FS), 1.0 / depth_d, rtol=0.05)
    # a quiet flight: the de-stress (a rise 60 samples before D) and the impact alone
    quiet = np.exp(-0.5 * ((np.arange(n) - (n - 61)) / 4.0) ** 2)
    quiet[-1] = -1.0
    shapes = [quiet + rng.normal(0.0, 0.3, n) for _ in range(128)]
    assert flight_ring(shapes, FS, 60 / FS) < 0.12
    # too few passages, or no flight to search, say nothing
    assert math.isnan(flight_ring(shapes[:5], FS, 60 / FS))
    assert math.isnan(flight_ring(shapes, FS, 8 / FS))


def test_a_ring_left_in_noise_flags_the_width_it_moves():
    # a 5 kHz mount of damping 0.05 with white noise of a tenth of the impact: the full
    # inverse raises the noise too much, so the poles are moved. Applied causally (as
    # without a zero-phase stage, here wiener_seconds=0) the ring they leave after each
    # impact has the passages take D a cycle or two late (the width 22% wide, with no
    # flag before flight_ring): flagged. By their gain alone, zero phase, the width
    # stands, unflagged. The flat sensor with the same noise keeps its width and no flag
    x = BearingSimulator(B, 2e-3, 20.0, F).read(int(2.0 * FS))
    noise = np.random.default_rng(7).normal(0.0, 1.18, x.size)
    y = through_modes(x, FS, [Mode(5000.0, 0.05)]) + noise
    e = feed(y, FS, equaliser=replace(ON, wiener_seconds=0.0))
    assert e.flight_ring > RING_SHARE
    assert FLAG_CHAIN in e.flags and e.width > 1.1 * 2e-3
    e = feed(y, FS)
    assert e.flight_ring < RING_SHARE
    assert_allclose(e.width, 2e-3, rtol=0.02)
    e = feed(x + noise, FS)
    assert e.flight_ring < 0.2
    assert FLAG_CHAIN not in e.flags
    assert_allclose(e.width, 2e-3, rtol=0.02)


@pytest.mark.parametrize('mode, fraction', [(Mode(9800.0, 0.03), True),
                                            (Mode(9800.0, 0.03), False), (None, True)])
def test_a_ring_near_the_nyquist_frequency_shows_with_d_to_a_fraction_of_a_sample(mode,
                                                                                  fraction):
    # impacts (narrow pulses at fractional sample times) through a 9.8 kHz mode of damping
    # 0.03 sampled at 25.6 kHz, in noise of 0.2 of the peak: the stream's decays show no
    # mode; the average shows it when each segment is shifted by D's fraction of a sample
    # (the mode turns 138 degrees a sample), not when D is rounded; no mode, no ring
    fs = 25600.0
    n = int(6.0 * fs)
    at = np.arange(0.01, 5.99, 0.00737) * fs
    x = np.zeros(n)
    for a in at:
        k = np.arange(int(a) - 6, int(a) + 7)
        x[k] -= np.exp(-0.5 * ((k - a) / 0.6) ** 2)
    y = ModeFilter(fs, mode).process(x) if mode else x
    y = y + np.random.default_rng(3).normal(0.0, 0.2 * np.abs(y).max(), n)
    eq = BlindEqualiser(fs, ON)
    for k in range(0, n, 6400):
        eq.process(y[k:k + 6400])
        done = at[(at >= k - 100) & (at < k + 6400 - 100)]
        eq.add_impacts(done if fraction else np.round(done))
    assert eq.modes == () and eq.sync_count == 256
    if mode is None or not fraction:
        assert eq.ringing == ()
        return
    assert len(eq.ringing) == 1
    assert_allclose(eq.ringing[0].frequency, 9800.0, rtol=0.005)
    assert_allclose(eq.ringing[0].damping, 0.03, rtol=0.1)


@pytest.mark.parametrize('seed', [7, 8])
def test_a_mount_the_noise_hides_from_the_equaliser_flags_the_width(seed):
    # a 1.5 mm spall behind a 10 kHz mount of damping 0.05, white noise of std 3 m/s^2:
    # the stream's decays show no mode, the passages take D late in the mount's ring
    # (4-5% wide); the average of their decays shows the mount and flags the width. The
    # flat sensor with the same noise shows no ring
    x = BearingSimulator(B, 1.5e-3, 20.0, F).read(int(3.0 * FS))
    noise = np.random.default_rng(seed).normal(0.0, 3.0, x.size)
    e = feed(through_modes(x, FS, [Mode(10000.0, 0.05)]) + noise, FS)
    assert e.chain_modes == ()
    assert FLAG_CHAIN in e.flags
    assert len(e.chain_ringing) == 1
    assert_allclose(e.chain_ringing[0].frequency, 10000.0, rtol=0.01)
    assert_allclose(e.chain_ringing[0].damping, 0.05, rtol=0.2)
    e = feed(x + noise, FS)
    assert e.chain_ringing == ()
    assert FLAG_CHAIN not in e.flags


def _feed_bearing(x, bearing, hz):
    # the estimator's own window (100 passages), as a node has it
    est = feed_estimator(x, FS, hz, bearing=bearing, window_passes=100)
    return est, est.estimate()


@pytest.mark.parametrize('seed', [2, 3])
def test_an_ensemble_behind_a_hidden_mount_is_timed_with_its_ring_undone(seed, monkeypatch):
    # a 1.5 mm spall under a 110 kg inner ring at 40 rps behind a 10 kHz mount of damping
    # 0.05, white noise of std 8.3 m/s^2 (half the impact): the single passages are too few
    # to trust, the stream's decays show no mode, the tracked impacts' ensemble gives the
    # width. The average of the impacts' decays rings at the mount, a share of its decay
    # under SYNC_MIN_SHARE (about 0.29: no flag); timed on the ringing passages the
    # ensemble takes D a quarter of the ring's period late (+8%), with the ring undone it
    # times the spall. The flat sensor (in noise it can resolve) has no such ring: the
    # same width either way
    bearing = Bearing(inner_mass=110.0)
    x = BearingSimulator(bearing, 1.5e-3, 40.0, bearing.inner_ring_weight).read(int(5 * FS))
    noise = np.random.default_rng(seed).normal(0.0, 1.0, x.size)
    mounted = through_modes(x, FS, [Mode(10000.0, 0.05)]) + 8.3 * noise
    est, e = _feed_bearing(mounted, bearing, 40.0)
    mode, _, share = est._equaliser.sync_ring
    assert e.chain_modes == () and e.chain_ringing == ()
    assert_allclose(mode.frequency, 10000.0, rtol=0.01)
    assert estimator_module.UNRING_SHARE <= share < SYNC_MIN_SHARE
    assert e.basis == 'ensemble'
    assert_allclose(e.width, 1.5e-3, rtol=0.015)
    flat = _feed_bearing(x + 3.0 * noise, bearing, 40.0)[1]
    assert_allclose(flat.width, 1.5e-3, rtol=0.02)
    monkeypatch.setattr(estimator_module, 'UNRING_SHARE', math.inf)
    assert _feed_bearing(mounted, bearing, 40.0)[1].width > 1.05 * 1.5e-3
    assert _feed_bearing(x + 3.0 * noise, bearing, 40.0)[1].width == flat.width


def test_the_ring_a_gentle_inverse_leaves_is_undone_in_the_ensemble(monkeypatch):
    # a 4.5 mm spall under a 110 kg ring at 20 rps, 2% cage slip, behind a 5 kHz mode of
    # damping 0.05, white noise of std 3.1 m/s^2 (a ninth of the impact): the stream's fit
    # finds the mode but undoes it only in part for the noise (its poles moved to a
    # damping of about 0.11), and the single passages take a later cycle of what is left
    # for D (+39%). The check's ensemble, timed with the moved poles undone too, disagrees
    # and, over SWITCH_PASSAGES passages, gives the width; with that left out it does not
    bearing = Bearing(inner_mass=110.0)
    sim = BearingSimulator(bearing, 4.5e-3, 20.0, bearing.inner_ring_weight,
                           sensor=SensorOptions(slip=0.02), seed=4500)
    frames = list(sim.frames(1024, int(10 * FS) // 1024))
    x = np.concatenate([f.samples for f in frames])
    speeds = [f.shaft_hz for f in frames]
    x = through_modes(x, FS, [Mode(5000.0, 0.05)])
    x = x + np.random.default_rng(4).normal(0.0, 3.1, x.size)

    est = feed_estimator(x, FS, speeds=speeds, bearing=bearing)
    e = est.estimate()
    assert len(e.chain_modes) == 1 and est._equaliser.moved.size > 1
    assert_allclose(e.chain_modes[0].frequency, 5000.0, rtol=0.1)
    assert e.basis == 'ensemble' and FLAG_DISAGREE in e.flags
    assert_allclose(e.width, 4.5e-3, rtol=0.02)
    monkeypatch.setattr(SpallEstimator, '_unrung', lambda self, timing, segs: timing)
    assert abs(feed_estimator(x, FS, speeds=speeds, bearing=bearing).estimate().width
               / 4.5e-3 - 1.0) > 0.1


@pytest.mark.parametrize('seed', [1, 2])
def test_a_ring_left_by_a_gentle_inverse_has_the_ensemble_check_strong_impacts(
        seed, monkeypatch):
    # a 0.75 mm spall at 20 rps behind an 8 kHz mode of damping 0.05, white noise of std
    # 0.41 m/s^2 (a ninth of the impact): the stream's fit finds the mode and undoes it in
    # part (its poles moved), the impacts stand over CROSS_SNR noise stds, and the single
    # passages take a cycle of the ring the moved poles leave for D (+44%). Where poles
    # were moved the ensemble checks the passages however strong their impacts: it
    # disagrees and, over SWITCH_PASSAGES passages, gives the width
    x = BearingSimulator(B, 0.75e-3, 20.0, F, seed=seed).read(int(10 * FS))
    x = through_modes(x, FS, [Mode(8000.0, 0.05)])
    x = x + np.random.default_rng(seed).normal(0.0, 0.41, x.size)
    est = feed_estimator(x, FS)
    e = est.estimate()
    assert len(e.chain_modes) == 1 and est._equaliser.den.size > 1
    assert_allclose(e.chain_modes[0].frequency, 8000.0, rtol=0.05)
    assert est._impact_peak() > CROSS_SNR * est._detector.noise
    assert e.basis == 'ensemble' and FLAG_DISAGREE in e.flags
    assert e.n_passes >= SWITCH_PASSAGES
    assert_allclose(e.width, 0.75e-3, rtol=0.03)
    # the check only where the impacts are near the noise: the passages, unflagged
    monkeypatch.setattr(SpallEstimator, '_poles_moved', lambda self: False)
    e = feed_estimator(x, FS).estimate()
    assert e.basis == 'passages' and FLAG_DISAGREE not in e.flags
    assert e.width > 1.3 * 0.75e-3


def test_a_check_ensemble_as_sharp_as_the_passages_is_evidence_against_them():
    # phenomenological passages of a 1 mm spall (their 10 us impacts broader than the
    # general model's) at 20 rps behind an 8 kHz mode of damping 0.05, noise of a ninth of
    # the impact: the mode is found and its poles moved; applied causally (no zero-phase
    # stage) the passages take the ring left for D (+6.5%, window sharpness 0.686). The
    # check's ensemble, timed with the moved poles undone, is right but just under the
    # detector's 0.7 (0.698): as sharp as the passages it checks, it counts against them
    # (the width its, flagged). By their gain alone (the default) the passages read
    # -3.6%, unflagged
    tm = timing_model(B, 20.0, F)
    tad = float(np.interp(1e-3, tm.widths, tm.tti_ad))
    x, _ = passage_signal(FS, 10.0, 1.0 / B.ball_pass_frequency_outer(20.0), tad,
                          modes=(Mode(8000.0, 0.05),), seed=1)
    x = x + np.random.default_rng(1).normal(0.0, 0.44, x.size)
    est = feed_estimator(x, FS, equaliser=replace(ON, wiener_seconds=0.0))
    e = est.estimate()
    check = est._ensemble()[0]
    assert len(e.chain_modes) == 1 and est._equaliser.den.size > 1
    assert check.sharpness < est._detector.settings.impact_sharpness
    assert e.basis == 'ensemble' and FLAG_DISAGREE in e.flags
    assert_allclose(e.width, 1e-3, rtol=0.01)
    assert_allclose(e.tti_ad, tad, rtol=0.01)
    e = feed(x, FS)
    assert e.basis == 'passages'
    assert_allclose(e.width, 1e-3, rtol=0.05)


@pytest.mark.parametrize('seed', [7, 8])
def test_a_broad_mode_the_equaliser_leaves_does_not_split_the_passages(seed):
    # a 4.5 mm spall behind a 5 kHz mode of damping 0.2, noise of a tenth of its impact:
    # the mode is not found, and most passages took its ring 10-30 samples after A for D
    # (the median read 1 mm, flagged timing_scattered) until the first impact found just
    # before such an A became D, blunt as the mode leaves it and with a de-stress of 2.5
    # noise stds before it (2026-12-18). The flat sensor with the same noise: the same.
    x = BearingSimulator(B, 4.5e-3, 20.0, F).read(int(2.0 * FS))
    noise = np.random.default_rng(seed).normal(0.0, 2.3, x.size)
    e = feed(through_modes(x, FS, [Mode(5000.0, 0.2)]) + noise, FS)
    assert FLAG_SCATTER not in e.flags
    assert_allclose(e.width, 4.5e-3, rtol=0.01)
    e = feed(x + noise, FS)
    assert FLAG_SCATTER not in e.flags and FLAG_CHAIN not in e.flags
    assert_allclose(e.width, 4.5e-3, rtol=0.02)


@pytest.mark.parametrize('seed', [7, 8])
def test_passages_split_between_flight_and_ring_are_flagged(seed):
    # a 3 mm spall (14.37 kg, 10 rps) behind the gear mount at 25.6 kHz (a 10 kHz mode of
    # damping 0.05, which the equaliser does not find, shaft and mesh tones) with noise of
    # 0.5 m/s^2: most passages take the mount's ring after the first impact for A and D,
    # the median reads 0.9 mm, and the 90th percentile A-to-D time is several times the
    # median: flagged. Clean, the same chain reads 3 mm, its 90th percentile under
    # SCATTER_RATIO times the median; but two passages in five take the ring there too
    # (0.92 mm), the median's interval reaches down to them, and that flags it
    fs = 25600.0
    x = BearingSimulator(B, 3e-3, 10.0, F, sample_rate=fs).read(int(2.0 * fs))
    x = through_modes(x, fs, [Mode(10000.0, 0.05)])
    x = x + Tones((1.0, 0.5), 37, (2.0, 1.0, 0.5)).process(x.size, fs, 10.0)

    def tail_ratio(est):
        tti = [p.tti_ad for p in est.passes]
        return np.percentile(tti, 90) / np.median(tti)

    est = feed_estimator(x, fs, hz=10.0)
    e = est.estimate()
    assert_allclose(e.width, 3e-3, rtol=0.01)
    assert tail_ratio(est) < SCATTER_RATIO
    assert e.ci[0] < 0.35 * e.width and FLAG_SCATTER in e.flags
    est = feed_estimator(x + np.random.default_rng(seed).normal(0.0, 0.5, x.size), fs, hz=10.0)
    e = est.estimate()
    assert e.width < 0.5 * 3e-3
    assert tail_ratio(est) > SCATTER_RATIO and FLAG_SCATTER in e.flags


@pytest.mark.parametrize('hz', [10.0, 40.0])
def test_passages_that_time_the_de_stress_ring_are_flagged_and_overruled(hz):
    # behind an 8 kHz mount (damping 0.05) in white noise of a third of the impact, a 3 mm
    # spall's single passages take the ring the de-stress excites for D (a quarter of the
    # width, unflagged once); the tracked impacts' ensemble, which checks the passages
    # where their impacts are near the noise, times the flight: the two disagree. At 40
    # rps the check's ensemble holds over SWITCH_PASSAGES passages and gives the width; at
    # 10 rps (about 130 passages in its 4 s) the passages keep it, flagged
    x = BearingSimulator(B, 3e-3, hz, F).read(int(10.0 * FS))
    probe = SpallEstimator(B, FS, F, window_passes=10_000,
                           equaliser=EqualiserSettings(enabled=False))
    for k in range(0, x.size - 1023, 1024):
        probe.process(x[k:k + 1024], k / FS, hz)
    peak = np.median([np.abs(x[i - 1:i + 2]).max()
                      for i in (int(round(p.t_d * FS)) for p in probe.passes)])
    noise = np.random.default_rng(3109).normal(0.0, peak / 3.0, x.size)
    est = SpallEstimator(B, FS, F, window_passes=10_000, equaliser=ON)
    y = through_modes(x, FS, [Mode(8000.0, 0.05)]) + noise
    for k in range(0, y.size - 1023, 1024):
        est.process(y[k:k + 1024], k / FS, hz)
    assert abs(np.median([p.width for p in est.passes]) / 3e-3 - 1.0) > 0.5
    e = est.estimate()
    assert FLAG_DISAGREE in e.flags
    if hz == 40.0:
        assert e.basis == 'ensemble' and e.n_passes >= SWITCH_PASSAGES
        assert_allclose(e.width, 3e-3, rtol=0.03)
    else:
        assert e.basis == 'passages' and abs(e.width / 3e-3 - 1.0) > 0.5
    # the flat sensor with the same noise: passages and ensemble agree
    flat = feed(x + noise, FS, hz=hz)
    assert FLAG_DISAGREE not in flat.flags
    assert_allclose(flat.width, 3e-3, rtol=0.03)


def test_phenomenological_source_through_a_housing():
    # a source the equaliser was not tuned on: known A-to-D time, 1% slip, 5 kHz housing
    tm = timing_model(B, 20.0, F)
    tad = float(np.interp(3e-3, tm.widths, tm.tti_ad))
    x, _ = passage_signal(FS, 2.0, 1.0 / B.ball_pass_frequency_outer(20.0), tad, slip=0.01,
                          modes=(Mode(5000.0, 0.05),))
    assert_allclose(feed(x, FS).width, 3e-3, rtol=0.03)


def test_slip_spaces_passages_randomly_and_drift_moves_the_tachometer():
    sched = SpeedSchedule(100.0, slip=0.02, speed_drift=0.03, drift_seconds=0.5, seed=1)
    shaft, cage = zip(*[sched.advance(k * 0.01) for k in range(20000)])
    assert_allclose(np.std(cage), 0.02, rtol=0.05)
    assert_allclose(np.std(shaft), 0.03, rtol=0.25)
    sim = BearingSimulator(B, 2e-3, 20.0, F, sensor=SensorOptions(slip=0.02, speed_drift=0.02))
    speeds = [f.shaft_hz for f in sim.frames(1024, 30)]
    assert np.std(speeds) > 0.0 and abs(np.mean(speeds) / 20.0 - 1.0) < 0.05


def test_equaliser_follows_a_mount_that_warms():
    # a 5 kHz mount that softens by 10% as the machine warms (time constant 0.5 s): the
    # simulator retunes its mode as the stream goes, and the equaliser's refits (every
    # update_seconds, 5 s) follow it; the estimate of the last 1.5 s of a 7 s stream
    mount = Mode(5000.0, 0.05)
    sens = SensorOptions(modes=(mount,), warm_shift=-0.1, warm_seconds=0.5)
    sim = BearingSimulator(B, 2e-3, 20.0, F, sensor=sens)
    x = np.concatenate([f.samples for f in sim.frames(1024, int(7.0 * FS) // 1024)])
    # the stream rings at the warm frequency by its end (the spectral peak of its last
    # second, 1 Hz bins, against the analytic warming)
    f = np.fft.rfftfreq(int(FS), 1.0 / FS)
    tail = np.abs(np.fft.rfft(x[-int(FS):] * np.hanning(int(FS))))
    band = (f > 3000.0) & (f < 6000.0)
    warm = warmed(mount, -0.1, 0.5, 6.5).frequency
    assert_allclose(warm, 4500.0, rtol=1e-4)
    assert_allclose(f[band][np.argmax(tail[band])], warm, rtol=0.01)

    def estimate(update):
        est = SpallEstimator(B, FS, F, window_seconds=1.5,
                             equaliser=EqualiserSettings(update_seconds=update))
        for k in range(0, x.size - 1023, 1024):
            est.process(x[k:k + 1024], k / FS, 20.0)
        return est.estimate()

    e = estimate(5.0)
    assert len(e.chain_modes) == 1
    assert_allclose(e.chain_modes[0].frequency, 4500.0, rtol=0.01)
    assert_allclose(e.chain_modes[0].damping, 0.05, rtol=0.1)
    assert_allclose(e.width, 2e-3, rtol=0.03)
    assert FLAG_CHAIN not in e.flags
    # without the refits the equaliser keeps the cold mount of its first fit (0.25 s in)
    stale = estimate(1e6)
    assert stale.chain_modes[0].frequency > 4800.0


def test_tones_are_the_configured_harmonics():
    tones = Tones((1.0,), gear_teeth=10, gear_amplitudes=(0.5,))
    x = tones.process(51200, FS, 20.0)
    spec = np.abs(np.fft.rfft(x)) * 2 / x.size
    assert_allclose(spec[20], 1.0, rtol=1e-3)
    assert_allclose(spec[200], 0.5, rtol=1e-3)
    assert_allclose(np.sum(spec > 0.01), 2)
    # a mesh harmonic above the DAQ's anti-aliasing band (30 kHz at 51.2 kHz) is not there
    high = Tones((), gear_teeth=1500, gear_amplitudes=(1.0,)).process(51200, FS, 20.0)
    assert np.abs(high).max() == 0.0


def test_pwm_tones_are_the_carrier_and_its_sidebands():
    # a 4-pole-pair motor at 20 rps (electrical 80 Hz) on a drive switching at 8 kHz: the
    # carrier at 8 kHz and sidebands at 8000 +- 160 and +- 320 Hz, each with its amplitude;
    # they move with the shaft's speed, the carrier does not
    tones = Tones(pwm_hz=8000.0, pwm_amplitudes=(2.0, 1.0, 0.4), pole_pairs=4)
    x = tones.process(51200, FS, 20.0)
    spec = np.abs(np.fft.rfft(x)) * 2 / x.size
    lines = {7680: 0.4, 7840: 1.0, 8000: 2.0, 8160: 1.0, 8320: 0.4}
    assert_allclose([spec[f] for f in lines], list(lines.values()), rtol=1e-3)
    assert_allclose(np.sum(spec > 0.01), 5)
    at_25 = Tones(pwm_hz=8000.0, pwm_amplitudes=(2.0, 1.0), pole_pairs=4).process(51200, FS, 25.0)
    spec = np.abs(np.fft.rfft(at_25)) * 2 / at_25.size
    assert_allclose([spec[7800], spec[8000], spec[8200]], [1.0, 2.0, 1.0], rtol=1e-3)
    opts = sensor_options({'sensor.pwm.carrier': 8000.0, 'sensor.pwm.amplitudes': [2.0, 1.0],
                           'sensor.pwm.pole_pairs': 4})
    assert (opts.pwm_hz, opts.pwm_amplitudes, opts.pole_pairs) == (8000.0, (2.0, 1.0), 4)
    with pytest.raises(ValueError, match='pole_pairs'):
        SensorOptions(pwm_hz=8000.0, pwm_amplitudes=(1.0,), pole_pairs=0)


def test_bad_chain_settings_are_refused():
    with pytest.raises(ValueError, match='damping'):
        Mode(5000.0, 0.0)
    with pytest.raises(ValueError, match='gain'):
        Mode(5000.0, 0.05, 1.5)
    with pytest.raises(ValueError, match='slip'):
        SensorOptions(slip=0.5)
    with pytest.raises(ValueError, match='warm_shift'):
        SensorOptions(warm_shift=-0.8)
    with pytest.raises(ValueError, match='warm_seconds'):
        SensorOptions(warm_seconds=0.0)
    # a mode that would warm past the simulator's cell-rate Nyquist frequency (102.4 kHz)
    with pytest.raises(ValueError, match='once warm'):
        BearingSimulator(B, 2e-3, 20.0, F, sensor=SensorOptions(
            modes=(Mode(90e3, 0.05),), warm_shift=0.2))


def test_chain_parameters_are_checked_and_built():
    from spall_estimator.parameters import SIMULATOR_PARAMS
    spec = {s.name: s for s in SIMULATOR_PARAMS}['sensor.modes.frequencies']
    assert spec.check([5000.0, 9000.0]) is None
    assert 'decimal point' in spec.check([5000])
    assert 'out of range' in spec.check([-1.0])
    assert 'list of doubles' in spec.check(5000.0)
    opts = sensor_options({'sensor.modes.frequencies': [3000.0, 9000.0],
                           'sensor.modes.dampings': [0.02], 'sensor.slip': 0.01,
                           'sensor.modes.warm_shift': -0.05})
    assert opts.modes == (Mode(3000.0, 0.02), Mode(9000.0, 0.02)) and opts.slip == 0.01
    assert (opts.warm_shift, opts.warm_seconds) == (-0.05, 60.0)
    with pytest.raises(ValueError, match='2 damping values for 3 frequencies'):
        sensor_options({'sensor.modes.frequencies': [1e3, 2e3, 3e3],
                        'sensor.modes.dampings': [0.1, 0.2]})


def test_simulate_and_estimate_through_a_housing_on_the_command_line(tmp_path):
    import json
    import subprocess
    from conftest import executable
    cli = str(executable('spall-estimator'))
    bag = tmp_path / 'housing'
    result = subprocess.run([cli, 'simulate', '--width', '0.002', '--duration', '1.5', '--out',
                             str(bag), '--mode', '5000:0.05', '--slip', '0.01', '--quiet'],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    out = json.loads(subprocess.run([cli, 'estimate', '--bag', str(bag), '--json'],
                                    capture_output=True, text=True, timeout=300).stdout)
    assert_allclose(out['width_m'], 2e-3, rtol=0.05)
    # through the simulator's path (the mode at the 4x cell rate, then the anti-aliasing)
    # the decay fit reads this mode 5% high (5250 Hz; 4995 Hz when the same mode filters the
    # output-rate signal): the width is right all the same
    assert_allclose(min(out['chain_modes_hz'], key=lambda f: abs(f - 5000.0)), 5000.0,
                    rtol=0.08)
    assert out['chain_ringing_hz'] == []  # undone, so no ring is left to report
    assert out['truth']['sensor']['sensor.modes.frequencies'] == [5000.0]
    bad = subprocess.run([cli, 'simulate', '--width', '0.002', '--duration', '1', '--out',
                          str(tmp_path / 'bad'), '--mode', '5000:2'],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and 'damping ratio must lie in (0, 1]' in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_a_broad_housing_mode_does_not_hide_the_impact_behind_its_overshoot():
    # a 0.2-damped 5 kHz housing (too broad for the equaliser to take) turns the
    # de-stress into a rise and a broad dip 140 us after A, 130 us before the impact; the
    # dip is taken first and is not sharp. It used to hide the impact (within half a
    # ball-pass period of it): 2 mm at 40 kg, 40 rps read "at most 0.67 mm". The deepest
    # later candidate of the flight is tried too, and the impact is found
    bearing = Bearing(inner_mass=40.0)
    load = 40.0 * bearing.gravity
    x = BearingSimulator(bearing, 2e-3, 40.0, load).read(int(1.0 * FS))
    y = through_modes(x, FS, [Mode(5000.0, 0.2)])
    est = SpallEstimator(bearing, FS, load, window_passes=10_000, equaliser=ON)
    for k in range(0, y.size - 1023, 1024):
        est.process(y[k:k + 1024], k / FS, 40.0)
    e = est.estimate()
    assert 'below_lower_bound' not in e.flags
    assert e.n_passes > 0.9 * 144
    assert_allclose(e.width, 2e-3, rtol=0.05)


@pytest.mark.parametrize('order, cutoff, btype', [(2, 500.0, 'highpass'), (4, 8000.0, 'lowpass'),
                                                  (3, 120.0, 'highpass')])
def test_compiled_sections_filter_as_scipy_does(order, cutoff, btype):
    # the equaliser's high-pass by the compiled sections, against scipy's sosfilt: the same
    # outputs and states to the bit, over blocks that carry the state, at any amplitude
    rng = np.random.default_rng(order)
    sos = signal.butter(order, cutoff, btype, fs=51200.0, output='sos')
    x = rng.normal(size=30_000) * 10.0 ** rng.uniform(-3.0, 3.0, 30_000)
    zi = zj = np.zeros((sos.shape[0], 2))
    for a, b in ((0, 1), (1, 12800), (12800, 30_000)):
        y1, zi = signal.sosfilt(sos, x[a:b], zi=zi)
        y2, zj = kernels.sos_filter(sos, x[a:b], zj)
        assert np.array_equal(y1, y2) and np.array_equal(zi, zj)
    start = zj.copy()
    kernels.sos_filter(sos, x, zj)
    assert np.array_equal(zj, start)  # the states given are not changed
