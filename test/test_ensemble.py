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

"""Estimates from noisy streams: the impact tracker and the ensemble of passages (issue 16)."""

import math

import numpy as np
from numpy.testing import assert_allclose
import pytest
from spall_estimator.detection import ensemble as ensemble_module
from spall_estimator.detection.detector import EventDetector
from spall_estimator.detection.ensemble import BallPassLine, EnsembleSettings, ImpactTracker
from spall_estimator.detection.ensemble import DIRECT_PRODUCT, matched_filter, time_ensemble
from spall_estimator.detection.ensemble import track, track_direct
from spall_estimator.estimation.estimator import BASIS_ENSEMBLE, BASIS_PASSAGES, FLAG_HELD
from spall_estimator.estimation.estimator import FLAG_NOISE, HOLD_SECONDS
from spall_estimator.estimation.estimator import SpallEstimator, timing_model
from spall_estimator.physics.bearing import Bearing
from spall_estimator.simulation.phenomenological import passage_signal
from spall_estimator.simulation.sensor import SensorOptions
from spall_estimator.simulation.simulator import BearingSimulator

B = Bearing()
F = B.inner_mass * B.gravity
FS = 51200.0
HZ = 20.0
PERIOD = 1.0 / B.ball_pass_frequency_outer(HZ)


def analytic_passages(n, tti, impact, noise, seed, slip=0.0):
    """
    Passages with a known A and D: a Gaussian de-stress and a one-sample impact.

    Returns the signal [m/s^2], the sample of every impact and of every de-stress maximum.
    """
    rng = np.random.default_rng(seed)
    step = PERIOD * FS
    d = 200 + np.cumsum(step * (1.0 + slip * rng.normal(size=n)))
    length = int(d[-1] + step)
    t = np.arange(length)
    x = rng.normal(0.0, noise, length)
    width = 0.35 * tti * FS
    for i in d:
        a = i - tti * FS
        lo, hi = int(a - 6 * width), int(i + 2)
        x[lo:hi] += 0.4 * impact * np.exp(-0.5 * ((t[lo:hi] - a) / width) ** 2)
        x[int(round(i))] -= impact
    return x, np.round(d).astype(int)


def detector():
    return EventDetector(FS, lambda hz: (50e-6, 1.2e-3), B.ball_pass_frequency_outer)


def time_known(noise, seed, tti=400e-6):
    x, d = analytic_passages(600, tti, impact=10.0, noise=noise, seed=seed)
    det = detector()
    pre = int(1.5e-3 * FS) + 80
    segs = np.array([x[i - pre:i + 48] for i in d])
    return time_ensemble(segs, pre, FS, det.time_events, (50e-6, 1.2e-3), det.spike_kernel,
                         0.35, noise=noise)


def test_ensemble_times_known_events_exactly_without_noise():
    # A lies 400 us before D: the de-stress is a Gaussian centred there (A and D known
    # exactly: nothing else within 6 samples of either)
    t = time_known(1e-3, 0)
    assert t.resolved
    assert_allclose(t.tti_ad, 400e-6, rtol=1e-3)
    assert_allclose(t.impact, 10.0, rtol=0.01)


def test_ensemble_under_heavy_noise_is_unbiased_and_its_interval_honest():
    # noise std half the impact (single passages drown); 600 passages aligned on their
    # known impacts: over 12 noise draws the mean A-to-D time is the true one within three
    # standard errors, and the bootstrap's spread is the draws' spread
    runs = [time_known(5.0, seed) for seed in range(12)]
    assert sum(t.resolved for t in runs) >= 8   # (a spread over 2% of the time is not)
    tti = np.array([t.tti_ad for t in runs])
    boot = np.mean([np.std(t.tti_boot) for t in runs])
    assert abs(tti.mean() - 400e-6) < 3.0 * tti.std(ddof=1) / math.sqrt(tti.size)
    assert 0.6 < boot / tti.std(ddof=1) < 1.6
    assert tti.std() < 0.03 * 400e-6


def test_ensemble_aligned_on_a_bounce_times_the_weaker_first_impact():
    # under a heavy ring at a low speed the bounce 20 samples after the first impact is
    # the stronger event and the tracker aligns on it: the first impact (D) is weaker
    # than the stream's noise std, the bounce is not; the ensemble is resolved (its
    # alignment tested on the bounce) and times A to the first impact, not the bounce
    noise = 4.0
    x, d = analytic_passages(600, 400e-6, impact=12.0, noise=noise, seed=3)
    x[d] += 9.0          # a first impact of 3 m/s^2 after a de-stress of 4.8 m/s^2
    x[d + 20] -= 6.0     # and a bounce of 6 m/s^2 (the impact over the noise std: 0.75)
    det = detector()
    pre = int(1.5e-3 * FS) + 80
    segs = np.array([x[i + 20 - pre:i + 20 + 48] for i in d])
    t = time_ensemble(segs, pre, FS, det.time_events, (50e-6, 1.2e-3), det.spike_kernel,
                      0.35, noise=noise)
    assert t.resolved
    assert_allclose(t.tti_ad, 400e-6, rtol=0.01)
    assert_allclose(t.impact, 3.0, rtol=0.1)


#: an impact three samples wide (as the DAQ's anti-aliasing leaves it)
SHAPE = np.array([0.5, 1.0, 0.5])


def wandering_bounce_passages(seed, jitter):
    """
    Passages aligned on a later impact whose delay after D wanders (the tracker's view).

    A 1 ms flight (a de-stress of 5 m/s^2, a three-sample D of 8 m/s^2), then 0.6 ms later a
    deeper impact (12 m/s^2) whose delay after D scales with a speed spread over +/-5% and
    wanders by up to ``jitter`` samples more; noise std 4 m/s^2; 400 passages, each cut
    around its deeper impact. Returns the passages and the alignment column.
    """
    rng = np.random.default_rng(seed)
    n, pre, post = 400, int(2.6e-3 * FS) + 80, 48
    tti = 1e-3 * FS
    width = 0.35 * tti
    t = np.arange(pre + post, dtype=np.float64)
    segs = rng.normal(0.0, 4.0, (n, pre + post))
    for row in segs:
        delay = int(round(0.6e-3 * FS / rng.uniform(0.95, 1.05)))
        delay += int(rng.integers(-jitter, jitter + 1))
        d = pre - delay
        row += 5.0 * np.exp(-0.5 * ((t - (d - tti)) / width) ** 2)
        row[d - 1:d + 2] -= 8.0 * SHAPE
        row[pre - 1:pre + 2] -= 12.0 * SHAPE
    return segs, pre


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_ensemble_realigned_on_the_first_impact_where_a_later_one_wanders(seed, monkeypatch):
    # the general model's passages at 10 rps under a 3% drift (3-4.5 mm): the tracker aligns
    # on an impact 0.6-0.9 ms after D and 1.5 times as deep, whose delay follows the speed
    # and the ball's bounce: D, smeared in the average, falls under the share of the
    # deepest it needs and the later impact was timed (+18% in width, unflagged). Realigned
    # on D, the flight is timed to within a sample
    segs, pre = wandering_bounce_passages(seed, jitter=1)
    det = detector()
    args = (segs, pre, FS, det.time_events, (50e-6, 2.4e-3), det.spike_kernel, 0.35)
    t = time_ensemble(*args, noise=4.0)
    assert t.resolved
    assert abs(t.tti_ad - 1e-3) < 1.0 / FS
    # without the realignment the smeared D is passed over for the later impact
    monkeypatch.setattr(ensemble_module, 'REALIGN_TRIES', 0)
    blind = time_ensemble(*args, noise=4.0)
    assert blind.tti_ad > 1.4e-3


def test_ensemble_of_noise_alone_is_not_resolved():
    rng = np.random.default_rng(5)
    det = detector()
    segs = rng.normal(0.0, 1.0, (600, 200))
    t = time_ensemble(segs, 120, FS, det.time_events, (50e-6, 1.2e-3), det.spike_kernel,
                      0.35, noise=1.0)
    assert not t.resolved


@pytest.mark.parametrize('impact, share', [(4.0, 0.95), (3.0, 0.8)])
def test_tracker_follows_impacts_that_single_detection_misses(impact, share):
    # one-sample impacts at 4 (3) noise stds with 2% random spacing (cage slip), where a
    # 5-sigma detector finds 16% (2%) of them: the tracker takes one per period and puts
    # 95% (80%) of them within a sample of the true impact
    x, d = analytic_passages(700, 400e-6, impact=impact, noise=1.0, seed=7, slip=0.02)
    det = detector()
    tr = ImpactTracker(FS, det.spike_kernel, EnsembleSettings(max_passages=2000))
    for k in range(0, x.size - 1023, 1024):
        tr.process(k, x[k:k + 1024], 0.0, HZ, 1.0 / PERIOD, 1.2e-3)
    found = np.round(tr.times() * FS).astype(int)
    near = np.abs(found[:, None] - d[None, :]).min(axis=1)
    assert 0.98 * d.size <= found.size <= d.size
    assert np.mean(near <= 1) >= share
    # the spacing it measured: the nominal period (no mean slip)
    assert_allclose(tr.slip_factor, 1.0, atol=0.01)


def test_ball_pass_line_sees_periodic_impacts_under_noise():
    # one-sample impacts at 3 noise stds with their de-stress, 2% slip: a line at the
    # ball-pass frequency well above what noise alone reaches
    lines = []
    for impact in (0.0, 3.0):
        x, _ = analytic_passages(700, 400e-6, impact=impact, noise=1.0, seed=1, slip=0.02)
        line = BallPassLine(FS)
        for k in range(0, x.size, 1024):
            line.process(x[k:k + 1024])
        lines.append(line.line_db(1.0 / PERIOD))
    assert lines[0] < 13.0 < 16.0 < lines[1]


def pheno(width, ratio, seconds=10.0, slip=0.01, seed=11):
    tm = timing_model(B, HZ, F)
    tad = float(np.interp(width, tm.widths, tm.tti_ad))
    x, t_a = passage_signal(FS, seconds, PERIOD, tad, slip=slip, seed=seed)
    # the impact peak: the signal's extreme at D, as the benchmark's reference
    peak = float(np.median([-x[int((t + tad) * FS) - 2:int((t + tad) * FS) + 3].min()
                            for t in t_a[:50]]))
    noise = np.random.default_rng(seed).normal(0.0, peak / ratio, x.size) if ratio else 0.0
    return x + noise


def feed(x, ensemble=True, hz=HZ):
    est = SpallEstimator(B, FS, F, window_passes=10_000,
                         ensemble=EnsembleSettings(enabled=ensemble))
    for k in range(0, x.size - 1023, 1024):
        est.process(x[k:k + 1024], k / FS, hz)
    return est.estimate()


def test_ratio_three_within_three_percent_from_ten_seconds():
    e = feed(pheno(2.5e-3, 3.0))
    assert e.basis == BASIS_ENSEMBLE
    assert abs(e.width / 2.5e-3 - 1.0) < 0.03
    assert e.ci[0] <= e.width <= e.ci[1]
    assert 2.0 < e.snr < 4.5
    assert FLAG_NOISE not in e.flags
    # single passages alone: a few of the 700 resolved, and the estimate flagged so
    off = feed(pheno(2.5e-3, 3.0), ensemble=False)
    assert off.n_passes < 0.1 * e.n_passes
    assert {'few_passes', 'low_detection_rate'} & set(off.flags)


def test_general_model_at_ratio_three():
    sim = BearingSimulator(B, 2e-3, HZ, F, sample_rate=FS)
    clean = sim.read(int(10 * FS))
    probe = SpallEstimator(B, FS, F, window_passes=10_000)
    for k in range(0, clean.size - 1023, 1024):
        probe.process(clean[k:k + 1024], k / FS, HZ)
    at_d = [int(round(p.t_d * FS)) for p in probe.passes]
    peak = float(np.median([np.abs(clean[i - 1:i + 2]).max() for i in at_d]))
    noisy = clean + np.random.default_rng(4).normal(0.0, peak / 3.0, clean.size)
    e = feed(noisy)
    assert e.basis == BASIS_ENSEMBLE
    assert abs(e.width / 2e-3 - 1.0) < 0.03


def drifting(width, ratio, share=0.04, seconds=10.0, chunk=0.5, seed=11):
    """
    Phenomenological passages on a shaft drifting between 1 -/+ share of HZ, noise added.

    The speed follows a cosine from its low end through its high end and back, one step
    every ``chunk`` seconds, each step's passages at their own period and A-to-D time.
    Returns the signal [m/s^2] and the speed of each of its 1024-sample frames [Hz].
    """
    xs, speeds, peaks = [], [], []
    for k in range(int(seconds / chunk)):
        hz = HZ * (1.0 - share * math.cos(2.0 * math.pi * (k + 0.5) * chunk / seconds))
        tm = timing_model(B, hz, F)
        tad = float(np.interp(width, tm.widths, tm.tti_ad))
        x, t_a = passage_signal(FS, chunk, 1.0 / B.ball_pass_frequency_outer(hz), tad,
                                slip=0.01, seed=seed + k)
        xs.append(x)
        speeds.append(hz)
        peaks += [-x[int((t + tad) * FS) - 2:int((t + tad) * FS) + 3].min() for t in t_a[:5]]
    x = np.concatenate(xs)
    frame_hz = [speeds[min(int(k / FS / chunk), len(speeds) - 1)]
                for k in range(0, x.size - 1023, 1024)]
    noise = np.random.default_rng(seed).normal(0.0, float(np.median(peaks)) / ratio, x.size)
    return x + noise, frame_hz


def test_ratio_three_on_a_drifting_shaft():
    # the shaft drifts by 8% (a machine's speed wanders by a few %): the tracker keeps
    # its passages (it restarted at every 5% and the ensemble was never resolved) and the
    # ensemble, of the passages within 5% of the last speed, is read at their mean speed
    # (read at the last speed, 2.3% narrow)
    x, speeds = drifting(2.5e-3, 3.0)
    est = SpallEstimator(B, FS, F, window_passes=10_000)
    for j, k in enumerate(range(0, x.size - 1023, 1024)):
        est.process(x[k:k + 1024], k / FS, speeds[j])
    e = est.estimate()
    assert e.basis == BASIS_ENSEMBLE
    assert FLAG_NOISE not in e.flags
    assert abs(e.width / 2.5e-3 - 1.0) < 0.015
    # the passages of 19.2-20.2 Hz of the 19.2-20.8 Hz the shaft went through
    assert 0.4 * est._tracker.total < e.n_passes < 0.8 * est._tracker.total


def test_a_resolved_ensemble_is_held_while_the_next_ones_are_not():
    # 10 s at an impact-to-noise ratio of 3 (resolved), then 45 s of the same passages at
    # ratio 1 (never resolved alone): the last resolved width stands, flagged, for
    # HOLD_SECONDS of stream after it, then the estimate says noise_unresolved
    good = pheno(2.5e-3, 3.0, seconds=10.0)
    bad = pheno(2.5e-3, 1.0, seconds=45.0, seed=12)
    est = SpallEstimator(B, FS, F, window_passes=10_000)
    last_resolved = None
    held = []
    for k, x in enumerate(np.concatenate([good, bad])[i:i + 1024]
                          for i in range(0, good.size + bad.size - 1023, 1024)):
        t = k * 1024 / FS
        est.process(x, t, HZ)
        if k % 25:
            continue
        e = est.estimate()
        if e.basis == BASIS_ENSEMBLE and FLAG_HELD not in e.flags:
            last_resolved = (t, e.width)
        elif FLAG_HELD in e.flags:
            held.append((t, e.width))
    assert last_resolved is not None and held
    assert all(w == last_resolved[1] for _, w in held)
    assert abs(last_resolved[1] / 2.5e-3 - 1.0) < 0.05
    assert max(t for t, _ in held) - last_resolved[0] <= HOLD_SECONDS + 0.6
    end = est.estimate()
    assert FLAG_NOISE in end.flags and math.isnan(end.width)


def test_ratio_one_is_flagged_not_guessed():
    e = feed(pheno(2.5e-3, 1.0))
    assert FLAG_NOISE in e.flags
    assert math.isnan(e.width)
    assert e.line_db > 13.0     # the impacts are there: the envelope's line says so


def test_clean_stream_loses_nothing():
    x = pheno(2e-3, 0.0)
    on, off = feed(x), feed(x, ensemble=False)
    assert on.basis == BASIS_PASSAGES
    assert on.width == off.width and on.ci == off.ci and on.flags == off.flags


@pytest.mark.parametrize('std', [1e-3, 3.0])
def test_healthy_bearing_in_noise_is_not_flagged(std):
    # noise and nothing periodic: no spall seen, and no claim that one is hidden
    x = np.random.default_rng(9).normal(0.0, std, int(6 * FS))
    e = feed(x)
    assert math.isnan(e.width)
    assert FLAG_NOISE not in e.flags
    assert e.line_db < 13.0


@pytest.mark.parametrize('std', [0.0, 0.01, 0.05])
def test_healthy_bearing_with_varying_compliance_is_not_flagged(std):
    # the general model's healthy bearing vibrates at the ball-pass frequency (varying
    # compliance): a prominent line in the squared envelope, but of 0.15% of F_c / m_o
    # where a spall's is several percent, so no claim of hidden impacts
    sim = BearingSimulator(B, 0.0, HZ, F, sample_rate=FS,
                           sensor=SensorOptions(noise_std=std), seed=2)
    e = feed(sim.read(int(6 * FS)))
    assert math.isnan(e.width)
    assert FLAG_NOISE not in e.flags
    assert e.line_db > 20.0     # the periodic vibration is there
    assert e.line_amplitude < 0.2e-2 * B.load_distribution(F).central_load / B.outer_mass


@pytest.mark.parametrize('period, half, spikes', [(717.3, 59, 4.0), (300.7, 30, 4.0),
                                                  (100.2, 40, 4.0), (717.3, 59, 400.0)])
def test_distance_transform_gives_the_direct_programme(period, half, spikes):
    # the tracker's max-plus step by the envelope of parabolas, against trying every
    # predecessor: the same sequence scores and predecessors, bit for bit, over two
    # batches; huge isolated spikes put envelope maxima outside the windows (the fallback)
    rng = np.random.default_rng(3)
    n = 60_000
    score = rng.normal(size=n)
    score[::int(period)] += 4.0
    score[rng.integers(0, n, 20)] += spikes
    inv2var = 0.5 / (0.02 * period) ** 2
    out = []
    for f in (track, track_direct):
        delta, back = np.zeros(n), np.full(n, -1, dtype=np.int64)
        f(score, delta, back, 50, n // 3, 50, period, half, inv2var)
        f(score, delta, back, n // 3, n, 50, period, half, inv2var)
        out.append((delta, back))
    assert np.array_equal(out[0][0], out[1][0])
    assert np.array_equal(out[0][1], out[1][1])


def test_passages_come_oldest_first_from_the_doubled_ring():
    # each passage is kept twice so that the newest ones are one view of the buffer: over
    # a ring that has wrapped, the passages (all, since a time, near a speed) are the rows
    # kept, oldest first; the view cannot be written to; a selection that is not the
    # newest passages (the speed stepped since) is a copy
    tr = ImpactTracker(FS, detector().spike_kernel, EnsembleSettings(max_passages=40))
    tr.process(0, np.zeros(64), 0.0, HZ, B.ball_pass_frequency_outer(HZ), 1e-3)
    width = tr.passages().shape[1]
    assert tr.passages().shape == (0, width) and width > 0
    for i in range(100):
        tr._hz = HZ if i < 80 else 1.2 * HZ
        row = np.full(width, float(i))
        tr._keep(row, 0.01 * i, float(i), 0.0, -row)
    newest = tr.passages()
    assert_allclose(newest, np.repeat(np.arange(60.0, 100.0)[:, None], width, axis=1))
    assert not newest.flags.writeable
    with pytest.raises(ValueError):
        newest[0, 0] = 1.0
    assert_allclose(tr.passages(since=0.895)[:, -1], np.arange(90.0, 100.0))
    assert_allclose(tr.null_passages(since=0.895)[:, 0], -np.arange(90.0, 100.0))
    assert_allclose(tr.passages(near_hz=1.2 * HZ)[:, 0], np.arange(80.0, 100.0))
    older = tr.passages(near_hz=HZ)
    assert_allclose(older[:, 0], np.arange(60.0, 80.0))
    assert older.flags.writeable
    assert_allclose(tr.times(), 0.01 * np.arange(60, 100))


@pytest.mark.parametrize('noise, seed', [(0.0, 1), (2.0, 2), (5.0, 3)])
def test_compiled_bootstrap_times_every_resample_as_the_detector_does(noise, seed):
    # the detector's batch timer (one compiled loop over the resamples) against its
    # one-row timer called row by row: the same impacts and de-stresses to the bit
    x, d = analytic_passages(300, 400e-6, impact=10.0, noise=noise, seed=seed)
    det = detector()
    pre = int(1.5e-3 * FS) + 80
    segs = np.array([x[i - pre:i + 48] for i in d])
    args = (segs, pre, FS, det.time_events, (50e-6, 1.2e-3), det.spike_kernel, 0.35)
    loop = time_ensemble(*args, noise=noise)
    batch = time_ensemble(*args, noise=noise, rows_timer=det.time_first_impacts)
    assert loop.tti_boot.size == batch.tti_boot.size == 100
    assert np.array_equal(loop.tti_boot, batch.tti_boot)
    assert loop.tti_ad == batch.tti_ad and loop.resolved == batch.resolved


@pytest.mark.parametrize('n', [2048, 12800, 32768])
def test_matched_filter_by_fft_is_the_direct_correlation(n):
    # a 318-tap template (the tracker's at 20 rps) on batches either side of the switch
    rng = np.random.default_rng(n)
    h = rng.normal(size=318)
    y = rng.normal(size=n + h.size - 1)
    got = matched_filter(y, h)
    want = np.array([np.dot(y[i:i + h.size], h) for i in range(n)])
    assert got.size == n
    assert_allclose(got, want, rtol=0, atol=1e-11 * np.abs(want).max())
    assert (h.size * y.size > DIRECT_PRODUCT) == (n > 2048)   # both ways are tried
    with pytest.raises(ValueError, match='taps'):
        matched_filter(y[:10], h)
