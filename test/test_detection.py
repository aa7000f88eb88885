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

"""The streaming event detector: truth from the models, an analytic signal, chunking."""

import numpy as np
from numpy.testing import assert_allclose
import pytest
from spall_estimator.detection.detector import EventDetector, NOT_SHARP, UNRESOLVED
from spall_estimator.estimation.estimator import SpallEstimator
from spall_estimator.physics.bearing import Bearing
from spall_estimator.simulation.sensor import Decimator, SensorOptions
from spall_estimator.simulation.simulator import BearingSimulator

B = Bearing()
F = B.inner_ring_weight
FS = 51200.0


def detect(x, frame=1024, hz=20.0, bearing=B, load=F):
    est = SpallEstimator(bearing, FS, load, window_passes=100000)
    out = []
    for k in range(0, len(x), frame):
        out += est.process(x[k:k + frame], k / FS, hz)
    return est, out


@pytest.fixture(scope='module')
def general_2mm():
    sim = BearingSimulator(B, 2e-3, 20.0, F)
    x = sim.read(int(0.5 * FS))
    return x, sim.drain_events()


def test_events_match_the_model_truth(general_2mm):
    x, events = general_2mm
    _, passes = detect(x)
    entries = sorted(e.time for e in events if e.kind == 'entry')
    assert len(passes) >= len(entries) - 7  # the first 80 ms measure the noise
    for p in passes:
        ball_events = [e for e in events if e.time < p.t_d + 1e-3 and e.time > p.t_a - 1e-3]
        b = min((e.time for e in ball_events if e.kind == 'disconnect'),
                key=lambda t: abs(t - p.t_a))
        c = min((e.time for e in ball_events if e.kind == 'impact'),
                key=lambda t: abs(t - p.t_d))
        # A: the de-stress maximum, just before disconnection (Sect. 2.4)
        assert -30e-6 < p.t_a - b < 5e-6
        # D: the first impact's extreme, just after contact starts
        assert 0.0 < p.t_d - c < 45e-6


def test_frame_boundaries_do_not_matter(general_2mm):
    x, _ = general_2mm
    _, whole = detect(x, frame=len(x))
    for frame in (7, 1000, 4096):
        _, parts = detect(x, frame=frame)
        assert len(parts) == len(whole)
        assert_allclose([p.t_a for p in parts], [p.t_a for p in whole], rtol=0, atol=1e-9)
        assert_allclose([p.t_d for p in parts], [p.t_d for p in whole], rtol=0, atol=1e-9)


def synthetic(t_a, t_d, period, duration, amp_a=6.0, amp_d=10.0, noise=0.0, seed=0,
              impact_s=30e-6, smooth_impact=False, bounce=None):
    """
    Build a signal with the physics of Fig. 12 and nothing else.

    Each passage: a smooth positive de-stress peaking at t_a (a raised cosine, 160 us
    wide) and a sharp negative impact peaking at t_d (a half sine, ``impact_s`` = 30 us,
    or with ``smooth_impact`` a raised cosine after a Gaussian de-stress: a broad pulse
    smooth everywhere), computed at 16 times
    the rate and decimated with an anti-aliasing filter. ``bounce`` ``(delay [s], depth
    factor [1])`` adds a second impact that long after the first.
    """
    up = 16
    fine = np.arange(int(duration * FS * up)) / (FS * up)
    x = np.zeros_like(fine)
    for k in range(int(duration / period)):
        ta, td = t_a + k * period, t_d + k * period
        u = (fine - ta) / 80e-6
        if smooth_impact:  # smooth everywhere: a Gaussian de-stress of the same width
            x += amp_a * np.exp(-0.5 * (2.5 * u) ** 2)
        else:
            x += np.where(np.abs(u) < 1, amp_a * 0.5 * (1 + np.cos(np.pi * u)), 0.0)
        v = (fine - td + impact_s / 2) / impact_s
        shape = np.sin(np.pi * v) ** 2 if smooth_impact else np.sin(np.pi * v)
        x -= np.where((v > 0) & (v < 1), amp_d * shape, 0.0)
        if bounce is not None:
            v = v - bounce[0] / impact_s
            x -= np.where((v > 0) & (v < 1), bounce[1] * amp_d * shape, 0.0)
    # cell averages of the fine signal, then the project's decimator (as a DAQ would)
    cells = x.reshape(-1, up // 4).mean(axis=1)
    dec = Decimator(4)
    n = len(cells) // 4 - 64
    y = dec.process(cells[:dec.needed(n)], n)
    return y + np.random.default_rng(seed).normal(0.0, noise, n)


def test_analytic_fig12_signal_timing():
    period = 1.0 / B.ball_pass_frequency_outer(20.0)
    t_a, t_d = 5.0123e-3, 5.6071e-3
    y = synthetic(t_a, t_d, period, 0.5)
    det = EventDetector(FS, lambda hz: (0.0, 3e-3), B.ball_pass_frequency_outer)
    found = []
    for k in range(0, len(y), 1024):
        found += det.process(y[k:k + 1024], k / FS, 20.0)[0]
    assert len(found) >= 30
    k0 = [round((p.t_a - t_a) / period) for p in found]
    assert_allclose([p.t_a - t_a - k * period for p, k in zip(found, k0)], 0.0, atol=1.5e-6)
    assert_allclose([p.t_d - t_d - k * period for p, k in zip(found, k0)], 0.0, atol=1.5e-6)
    # with noise at 10% of the impact peak (as the detector sees it), the median A-to-D
    # time stays within 0.5%
    peak = float(np.median([-p.peak_d for p in found]))
    noisy = synthetic(t_a, t_d, period, 0.5, noise=0.1 * peak, seed=5)
    det.reset()
    found = []
    for k in range(0, len(noisy), 1024):
        found += det.process(noisy[k:k + 1024], k / FS, 20.0)[0]
    assert len(found) >= 30
    assert_allclose(np.median([p.tti_ad for p in found]), t_d - t_a, rtol=0.005)


def overshoot_case(impact_s=30e-6, overshoot_after=100e-6, tone=0.0, corner_tti=None):
    """
    Detect a first impact that an overshoot and a deeper bounce follow.

    The impact (``impact_s`` long) under the impact threshold (0.8 of the recent depths,
    which a bounce twice as deep 300 us later sets), then an overshoot 1.5 times the
    de-stress ``overshoot_after`` after it, and a 740 Hz tone of amplitude ``tone``
    [m/s^2]. :returns: the detector, the passages found and the true A-to-D time [s].
    """
    from spall_estimator.detection.detector import DetectorSettings
    period = 1.0 / B.ball_pass_frequency_outer(20.0)
    t_a, t_d = 5.0123e-3, 5.6071e-3
    y = synthetic(t_a, t_d, period, 0.5, impact_s=impact_s, bounce=(300e-6, 2.0))
    y = y + synthetic(t_d + overshoot_after, t_d, period, 0.5, amp_a=9.0, amp_d=0.0)
    y = y + tone * np.sin(2.0 * np.pi * 740.0 * np.arange(y.size) / FS + 0.3)
    det = EventDetector(FS, lambda hz: (0.0, 3e-3), B.ball_pass_frequency_outer,
                        settings=DetectorSettings(impact_fraction=0.8), corner_tti=corner_tti)
    found = []
    for k in range(0, len(y), 1024):
        found += det.process(y[k:k + 1024], k / FS, 20.0)[0]
    return det, found, t_d - t_a


def test_an_impact_just_before_a_is_d_and_its_overshoot_is_not_a():
    # the bounce is the candidate and the overshoot the highest maximum of its A window, a
    # pair 200 us apart (the median read 200 us: the large spalls behind resonant chains,
    # 70-87% short). An impact within 0.25 ms before that A, sharp, with a clear de-stress
    # before it, is D instead
    _, found, tti = overshoot_case()
    assert len(found) >= 25
    assert_allclose(np.median([p.tti_ad for p in found]), tti, rtol=0.005)


def test_a_blunt_impact_just_before_a_is_d_where_the_flight_is_long():
    # as above, with an impact 80 us long (a broad mode the equaliser cannot see, damping
    # 0.2, blunts it to a sharpness of 0.6, under the 0.7 of a sharp spike): 600 us after
    # A, far past the 100 us within which a blunt spike is a re-loading corner, it is D
    # all the same (required sharp, it was passed over: the median read 206 us; the large
    # spalls behind 8-12 kHz modes of damping 0.2 at 25.6 kHz, 70-77% short)
    _, found, tti = overshoot_case(impact_s=80e-6, overshoot_after=110e-6,
                                   corner_tti=lambda hz: 100e-6)
    assert len(found) >= 25
    assert np.median([p.sharpness for p in found]) < 0.7
    assert_allclose(np.median([p.tti_ad for p in found]), tti, rtol=0.005)


def test_an_impact_just_before_a_is_d_where_a_tone_raises_the_noise_level():
    # the overshoot case with a 740 Hz gear tone of 1.5 m/s^2: the robust noise level is
    # the tone's, 1.48 m/s^2, and the de-stress (6 m/s^2) four of its stds, as behind the
    # gear mount at 25.6 kHz (7 m/s^2 over 1.8: 3 and 4.5 mm read 72-76% short). A
    # de-stress of 2.5 noise stds, as a passage needs, lets the impact before A be D (six
    # stds were required: the median read 200 us)
    det, found, tti = overshoot_case(tone=1.5)
    assert_allclose(det.noise, 1.5, rtol=0.05)
    assert len(found) >= 25
    assert_allclose(np.median([p.tti_ad for p in found]), tti, rtol=0.005)


@pytest.mark.parametrize('share', [None, 10.0])
def test_the_first_impact_is_d_when_noise_hides_it_behind_a_deeper_bounce(share, monkeypatch):
    """A bounce twice as deep 250 us after the impact: D stays the first impact in noise."""
    from spall_estimator.detection import detector
    if share is not None:  # the control: without the look-back, the bounce is taken
        monkeypatch.setattr(detector, 'FIRST_IMPACT_SHARE', share)
    period = 1.0 / B.ball_pass_frequency_outer(20.0)
    t_a, t_d = 5.0123e-3, 5.6071e-3
    clean = synthetic(t_a, t_d, period, 0.5, bounce=(250e-6, 2.0))
    det = EventDetector(FS, lambda hz: (0.0, 3e-3), B.ball_pass_frequency_outer)
    found = []
    for k in range(0, len(clean), 1024):
        found += det.process(clean[k:k + 1024], k / FS, 20.0)[0]
    assert_allclose(np.median([p.tti_ad for p in found]), t_d - t_a, rtol=0.005)
    # noise whose std is a quarter of the first impact's depth: the first impact mostly
    # stays under the detector's five-std threshold, its bounce not
    depth = float(np.median([-p.peak_d for p in found]))
    noisy = synthetic(t_a, t_d, period, 1.0, noise=0.25 * depth, seed=4,
                      bounce=(250e-6, 2.0))
    det.reset()
    found = []
    for k in range(0, len(noisy), 1024):
        found += det.process(noisy[k:k + 1024], k / FS, 20.0)[0]
    assert len(found) >= 40
    tti = float(np.median([p.tti_ad for p in found]))
    if share is None:
        assert_allclose(tti, t_d - t_a, rtol=0.015)  # seeds 3-5: 0.6-1.1%
    else:
        assert tti > t_d - t_a + 200e-6


def test_a_broad_reloading_is_no_impact():
    """A de-stress followed by a broad re-loading (no flight, no strike) gives no passage."""
    period = 1.0 / B.ball_pass_frequency_outer(20.0)
    det = EventDetector(FS, lambda hz: (0.0, 3e-3), B.ball_pass_frequency_outer)
    for width, sharp in ((30e-6, True), (300e-6, False)):
        y = synthetic(5.0123e-3, 5.2e-3 + width / 2, period, 0.5, amp_d=15.0, impact_s=width,
                      noise=0.1, smooth_impact=not sharp)
        det.reset()
        found, rejected = [], []
        for k in range(0, len(y), 1024):
            f, r = det.process(y[k:k + 1024], k / FS, 20.0)
            found += f
            rejected += r
        if sharp:
            assert len(found) >= 30 and not rejected
        else:
            # the passages are recognised as ones whose impact is not resolved (at most
            # the lower bound); the noise lets at most one in twenty pass for a flight
            assert len(rejected) >= 25 and len(found) <= 0.05 * len(rejected)
            assert {r.reason for r in rejected} == {NOT_SHARP} and NOT_SHARP in UNRESOLVED


def test_reduced_model_signal_is_detected_too():
    x = BearingSimulator(B, 3e-3, 20.0, F, model='reduced').read(int(0.5 * FS))
    est, passes = detect(x)
    assert len(passes) >= 30
    assert_allclose(est.estimate().width, 3e-3, rtol=0.02)


@pytest.mark.parametrize('sensor', [
    SensorOptions(offset=5.0),
    SensorOptions(noise_std=1.0, offset=-2.0, resonance_hz=12000.0, resonance_damping=0.1),
    # a sensor ringing at 6-8 kHz makes every impact less sharp (a ratio of 0.60-0.72, under
    # the threshold): these impacts come too long after A to be the corner of a re-loading
    SensorOptions(resonance_hz=8000.0, resonance_damping=0.05),
    SensorOptions(noise_std=0.5, resonance_hz=6000.0, resonance_damping=0.05)])
def test_sensor_options(sensor):
    x = BearingSimulator(B, 2e-3, 20.0, F, sensor=sensor, seed=3).read(int(1.0 * FS))
    est, passes = detect(x)
    # about 66 passages in the second after the warm-up
    assert len(passes) >= 60
    assert_allclose(est.estimate().width, 2e-3, rtol=0.05)


def test_healthy_bearing_gives_no_passage():
    x = BearingSimulator(B, 0.0, 20.0, F, sensor=SensorOptions(noise_std=0.5),
                         seed=1).read(int(1.0 * FS))
    est, passes = detect(x)
    assert passes == []
    e = est.estimate()
    assert np.isnan(e.width) and 'few_passes' in e.flags


def test_noise_free_healthy_bearing_is_not_called_a_small_spall():
    # the balls' smooth passage is all there is: no de-stress stands out of it
    x = BearingSimulator(B, 0.0, 20.0, F).read(int(1.0 * FS))
    est, passes = detect(x)
    e = est.estimate()
    assert passes == [] and np.isnan(e.width) and 'below_lower_bound' not in e.flags


def test_missing_or_absurd_speed_is_flagged(general_2mm):
    x, _ = general_2mm
    est = SpallEstimator(B, FS, F)
    assert est.process(x[:4096], 0.0, None) == []
    assert 'speed_missing' in est.estimate().flags
    assert est.process(x[4096:8192], 0.08, 1e5) == []
    assert 'speed_out_of_range' in est.estimate().flags
    for k in range(8192, len(x), 1024):
        est.process(x[k:k + 1024], k / FS, 20.0)
    e = est.estimate()
    assert 'speed_missing' not in e.flags and e.n_passes > 10


def test_impact_fraction_follows_the_stream_rate():
    from spall_estimator.detection.detector import DetectorSettings, impact_fraction_at
    s = DetectorSettings()
    assert impact_fraction_at(s, 51200.0) == s.impact_fraction == 0.35
    assert impact_fraction_at(s, 102400.0) == s.impact_fraction
    assert impact_fraction_at(s, 25600.0) == s.impact_fraction_low_rate == 0.5
    assert impact_fraction_at(s, 20000.0) == s.impact_fraction_low_rate
    # log-linear: the geometric mean of the two rates lies half way
    assert_allclose(impact_fraction_at(s, 25600.0 * 2 ** 0.5), 0.425, rtol=1e-12)


@pytest.mark.parametrize('width, mass, hz', [(1e-3, 14.37, 20.0), (0.75e-3, 14.37, 10.0),
                                             (1.5e-3, 110.0, 20.0)])
def test_a_25600_hz_stream_times_the_first_impact_not_a_flight_wiggle(width, mass, hz):
    # through a 25.6 kHz DAQ's anti-aliasing the impact's spike loses depth and a wiggle
    # of the flight, about 110 us after A, reached 0.35 of it: 1 mm read 28% low, 0.75 mm
    # 19% low, 1.5 mm under the 110 kg ring 18% high. With the rate's fraction (0.5) the
    # first impact is the impact
    bearing = Bearing(inner_mass=mass)
    load = mass * bearing.gravity
    fs = 25600.0
    x = BearingSimulator(bearing, width, hz, load, sample_rate=fs).read(int(1.0 * fs))
    est = SpallEstimator(bearing, fs, load, window_passes=10_000)
    for k in range(0, x.size - 1023, 1024):
        est.process(x[k:k + 1024], k / fs, hz)
    e = est.estimate()
    assert e.n_passes >= 0.9 * bearing.ball_pass_frequency_outer(hz)
    assert_allclose(e.width, width, rtol=0.03)
