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

"""Estimation: timing model, interval, accuracy on the general model, the estimate command."""

import json
import math
import subprocess

from conftest import executable, simulate_bag
import numpy as np
from numpy.testing import assert_allclose
import pytest
from spall_estimator.estimation import estimator as estimator_module
from spall_estimator.estimation.estimator import _node_speed, _segments, CORNER_WIDTH_FACTOR
from spall_estimator.estimation.estimator import FLAG_SCATTER, SCATTER_INTERVAL
from spall_estimator.estimation.estimator import median_interval, RELOAD_WIDTH_FACTOR
from spall_estimator.estimation.estimator import SpallEstimator, timing_model
from spall_estimator.physics import closed_form as cf
from spall_estimator.physics.bearing import Bearing
from spall_estimator.simulation.phenomenological import passage_signal
from spall_estimator.simulation.sensor import SensorOptions
from spall_estimator.simulation.simulator import BearingSimulator

B = Bearing()
F = B.inner_ring_weight
FS = 51200.0


def test_timing_model_is_the_closed_form_plus_the_segments():
    model = timing_model(B, 20.0, F)
    for width in (1e-3, 2e-3, 3.5e-3):
        ab, cd = _segments(B, 20.0, F, width)
        # Sect. 2.4: A comes just before B; the impact force peaks some 15-25 us after C
        assert 0.0 < ab < 10e-6 and 10e-6 < cd < 30e-6
        t_ad = cf.tti_from_width(B, width, 20.0, F, 'polar-exact') + ab + cd
        w, flags = model.width(t_ad)
        assert flags == ()
        assert_allclose(w, width, rtol=2e-3)
    lo, hi = model.window
    assert model.width(0.5 * lo) == (model.lower_bound, ('below_lower_bound',))
    assert model.width(2.0 * hi)[1] == ('beyond_floor_limit',)
    assert model.lower_bound >= cf.lower_bound(B, 20.0, F)


@pytest.mark.parametrize('hz', [10.35, 29.95, 57.0])
def test_timing_model_between_speed_nodes_is_the_forward_model_at_its_speed(hz):
    # the table at a speed between two nodes of the grid is interpolated from theirs: it
    # must still invert the forward model (Eq. 21-25 plus the segments) at its own speed
    model = timing_model(B, hz, F)
    below = timing_model(B, _node_speed(math.floor(70 * math.log2(hz / 10.0))), F)
    for width in (0.9e-3, 2e-3, 4e-3):
        t_ad = cf.tti_from_width(B, width, hz, F, 'polar-exact') + sum(
            _segments(B, hz, F, width))
        w, flags = model.width(t_ad)
        assert flags == ()
        assert_allclose(w, width, rtol=2e-3)
        # the node below is slower: the same time there is a narrower spall, by about the
        # ratio of the speeds (up to 1%), far more than the tolerance above
        assert below.width(t_ad)[0] < w * (1.0 - 0.1 * (1.0 - below.shaft_hz / hz))
    with pytest.raises(ValueError, match='positive number of hertz'):
        timing_model(B, 0.0, F)


def test_median_interval_covers_the_median():
    rng = np.random.default_rng(0)
    hits = 0
    for _ in range(400):
        _, lo, hi = median_interval(rng.normal(size=50))
        hits += lo <= 0.0 <= hi
    # a 95% interval: the binomial spread of 400 trials is about 1.1%
    assert 0.92 <= hits / 400 <= 0.985
    assert median_interval([3.0, 1.0, 2.0]) == (2.0, 1.0, 3.0)
    # a higher level gives a wider interval
    x = rng.normal(size=200)
    assert median_interval(x, 0.99)[1] < median_interval(x, 0.95)[1]
    assert all(math.isnan(v) for v in median_interval([]))


def run_estimator(bearing, width, hz, load, method='polar-exact', noise=0.0, seconds=1.0):
    sim = BearingSimulator(bearing, width, hz, load, sensor=SensorOptions(noise_std=noise),
                           seed=11)
    est = SpallEstimator(bearing, FS, load, method=method, window_passes=100000)
    for frame in sim.frames(1024, int(seconds * FS / 1024)):
        est.process(frame.samples, frame.t0, hz)
    return est.estimate()


CASES = [(2e-3, 14.37, 20.0), (1e-3, 40.0, 20.0), (3e-3, 110.0, 40.0), (4.5e-3, 40.0, 10.0),
         (1.5e-3, 14.37, 40.0), (0.75e-3, 14.37, 10.0)]


def test_passages_split_between_two_impact_times_are_flagged_not_averaged(monkeypatch):
    # phenomenological passages (known A and D) alternating between the A-to-D times of a
    # 2 mm and of a 2.4 mm spall, half each: the median's 95% interval (order statistics
    # on either side of the middle) holds both, so it spans about 20% of the width, and the
    # window carries timing_scattered; all passages at the 2 mm time: one population, no
    # flag, the width within 1% and its interval under SCATTER_INTERVAL
    tm = timing_model(B, 20.0, F)
    tad = [float(np.interp(w, tm.widths, tm.tti_ad)) for w in (2e-3, 2.4e-3)]
    period = 1.0 / B.ball_pass_frequency_outer(20.0)

    def estimate(x):
        est = SpallEstimator(B, FS, F, window_passes=10_000)
        for k in range(0, x.size - 1023, 1024):
            est.process(x[k:k + 1024], k / FS, 20.0)
        return est.estimate()

    one, _ = passage_signal(FS, 2.0, period, tad[0])
    e = estimate(one)
    assert FLAG_SCATTER not in e.flags
    assert_allclose(e.width, 2e-3, rtol=0.01)
    assert e.ci[1] - e.ci[0] < SCATTER_INTERVAL * e.width
    split = passage_signal(FS, 2.0, 2 * period, tad[0])[0] + \
        passage_signal(FS, 2.0, 2 * period, tad[1], first=2e-3 + period)[0]
    e = estimate(split)
    assert e.n_passes > 100 and FLAG_SCATTER in e.flags
    assert e.ci[0] < 2.05e-3 and e.ci[1] > 2.3e-3
    # the split is not one a tenth of whose times are SCATTER_RATIO times the median: the
    # interval is what tells it
    monkeypatch.setattr(estimator_module, 'SCATTER_INTERVAL', math.inf)
    assert FLAG_SCATTER not in estimate(split).flags


@pytest.mark.parametrize('noise_fraction, mean_bound', [(0.0, 0.02), (0.1, 0.05)])
def test_accuracy_on_the_general_model(noise_fraction, mean_bound):
    """A subset of benchmarks/eval_accuracy.py: mean error 2% clean, 5% with noise."""
    errors = []
    for width, mass, hz in CASES:
        bearing = Bearing(inner_mass=mass)
        load = mass * 9.81
        # noise: a fraction of the impact peak, as the detector sees it on the clean signal
        clean = run_estimator(bearing, width, hz, load, seconds=0.5)
        noise = noise_fraction * clean.impact_peak if noise_fraction else 0.0
        e = run_estimator(bearing, width, hz, load, noise=noise)
        assert e.flags == (), (width, mass, hz, e.flags)
        assert e.ci[0] <= e.width <= e.ci[1]
        assert e.n_passes > 0.7 * bearing.ball_pass_frequency_outer(hz)
        errors.append(abs(e.width / width - 1.0))
    assert np.mean(errors) < mean_bound, errors
    assert max(errors) < 1.5 * mean_bound, errors


@pytest.mark.parametrize('hz', [10.0, 20.0])
def test_below_the_lower_bound_is_flagged_not_guessed(hz):
    """
    0.75 mm under the 110 kg ring: no ball flies (the bound is 0.91 mm).

    The passages' spikes are re-loading corners, so the estimate is an upper limit: the
    widest spall whose flight is too short to tell from a corner, 1.7 times the bound
    (``flight_unresolved``), with an interval from 0 that holds the true width. In noise
    no spike is left, only the de-stresses once a ball-pass period, and the claim is the
    same: no impact seen does not prove that no ball flies (1 mm, 13% over the bound,
    would look the same).
    """
    bearing = Bearing(inner_mass=110.0)
    load = 110.0 * 9.81
    bound = timing_model(bearing, hz, load).lower_bound
    assert bound > 0.75e-3
    x = BearingSimulator(bearing, 0.75e-3, hz, load).read(int(1.0 * FS))
    # clean, and with noise of 10% of the deepest trough (there is no impact to scale by)
    for noise in (0.0, 0.1 * -x.min()):
        y = x + np.random.default_rng(4).normal(0.0, noise, x.size) if noise else x
        est = SpallEstimator(bearing, FS, load, window_passes=100000)
        for k in range(0, len(y), 1024):
            est.process(y[k:k + 1024], k / FS, hz)
        e = est.estimate()
        assert 'flight_unresolved' in e.flags and 'below_lower_bound' not in e.flags, \
            (hz, noise, e)
        assert (e.n_rejected == 0) == bool(noise)   # in noise: no spike at all
        assert_allclose(e.width, CORNER_WIDTH_FACTOR * bound, rtol=1e-3)
        assert e.ci[0] <= 0.75e-3 <= e.ci[1] == e.width


def test_a_flight_too_short_to_time_is_bounded_by_the_corner_not_the_lower_bound():
    """
    0.75 mm under the 40 kg ring at 40 rps: 13% over the lower bound, a 14 us flight.

    The ball flies (polar-exact B to C 14 us, under a sample), so "at most the lower
    bound" (0.67 mm) would be false; the passages cannot be told from corners, and the
    claim is at most the corner width, which holds the true width.
    """
    bearing = Bearing(inner_mass=40.0)
    load = 40.0 * bearing.gravity
    bound = timing_model(bearing, 40.0, load).lower_bound
    assert bound < 0.75e-3 < CORNER_WIDTH_FACTOR * bound
    assert cf.tti_from_width(bearing, 0.75e-3, 40.0, load, 'polar-exact') < 1.0 / FS
    x = BearingSimulator(bearing, 0.75e-3, 40.0, load).read(int(1.0 * FS))
    est = SpallEstimator(bearing, FS, load, window_passes=100000)
    for k in range(0, x.size - 1023, 1024):
        est.process(x[k:k + 1024], k / FS, 40.0)
    e = est.estimate()
    assert 'flight_unresolved' in e.flags and 'below_lower_bound' not in e.flags
    assert_allclose(e.width, CORNER_WIDTH_FACTOR * bound, rtol=1e-3)
    assert e.ci[0] <= 0.75e-3 <= e.ci[1] == e.width


def test_an_impact_the_daq_takes_away_leaves_a_bound_not_the_re_loading_s_width():
    """
    1.5 mm under the 110 kg ring at 40 rps, sampled at 25.6 kHz.

    At 51.2 kHz the impact is a spike a sample long and the width reads within 3%. At
    25.6 kHz the DAQ's anti-aliasing takes that spike; what is left after A is the broad
    trough of the re-loading, 119 us later: 2.12 mm (+41%) as a width. The estimate is
    then an upper limit, at most what the passages read (under RELOAD_WIDTH_FACTOR lower
    bounds), whose interval from 0 holds the width, while 2 mm at the same rate, whose
    impact the DAQ passes, keeps its width.
    """
    bearing = Bearing(inner_mass=110.0)
    load = 110.0 * bearing.gravity
    bound = RELOAD_WIDTH_FACTOR * timing_model(bearing, 40.0, load).lower_bound
    for fs, width, bounded in ((51200.0, 1.5e-3, False), (25600.0, 1.5e-3, True),
                               (25600.0, 2e-3, False)):
        x = BearingSimulator(bearing, width, 40.0, load, sample_rate=fs).read(int(1.0 * fs))
        est = SpallEstimator(bearing, fs, load, window_passes=100000)
        for k in range(0, x.size - 1023, 1024):
            est.process(x[k:k + 1024], k / fs, 40.0)
        e = est.estimate()
        if bounded:
            assert 'flight_unresolved' in e.flags, e
            assert width < e.width < bound
            assert e.ci[0] == 0.0 and e.ci[1] == e.width
        else:
            assert 'flight_unresolved' not in e.flags, (fs, e)
            assert_allclose(e.width, width, rtol=0.03)


def test_a_few_passages_timing_the_re_loading_give_a_bound_too():
    """
    0.75 mm under the Table 1 ring at 40 rps, sampled at 25.6 kHz.

    A third of the ball passes give a passage (``low_detection_rate``), and those time the
    re-loading's trough (+55% as a width): the estimate is an upper limit that holds the
    width, not a width.
    """
    fs = 25600.0
    x = BearingSimulator(B, 0.75e-3, 40.0, F, sample_rate=fs).read(int(1.0 * fs))
    est = SpallEstimator(B, fs, F, window_passes=100000)
    for k in range(0, x.size - 1023, 1024):
        est.process(x[k:k + 1024], k / fs, 40.0)
    e = est.estimate()
    assert 'low_detection_rate' in e.flags and 'flight_unresolved' in e.flags, e
    assert 0.75e-3 < e.width < RELOAD_WIDTH_FACTOR * timing_model(B, 40.0, F).lower_bound
    assert e.ci == (0.0, e.width)


def test_impact_after_a_sharp_de_stress_onset():
    # at 110 kg and 40 rps the de-stress starts with a kink as sharp as an impact; the
    # impact is the fall after it, 6 samples later
    bearing = Bearing(inner_mass=110.0)
    e = run_estimator(bearing, 1.5e-3, 40.0, 110.0 * 9.81, seconds=0.5)
    assert e.flags == ()
    assert_allclose(e.width, 1.5e-3, rtol=0.02)


def test_load_aware_beats_the_literature_expression():
    bearing = Bearing(inner_mass=110.0)
    exact = run_estimator(bearing, 2e-3, 20.0, 110 * 9.81)
    eq12 = run_estimator(bearing, 2e-3, 20.0, 110 * 9.81, method='reference')
    assert abs(exact.width / 2e-3 - 1) < 0.02
    assert abs(eq12.width / 2e-3 - 1) > 5 * abs(exact.width / 2e-3 - 1)


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    return simulate_bag(tmp_path_factory.mktemp('est') / 'bag', 0.003, 1.0, start_stamp=10)


def test_estimate_command_json(bag):
    result = subprocess.run([str(executable('spall-estimator')), 'estimate', '--bag', str(bag),
                             '--json'], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    for key in ('width_m', 'width_ci_m', 'tti_s', 'n_passes', 'n_rejected', 'method', 'flags',
                'passes'):
        assert key in out
    assert_allclose(out['width_m'], 3e-3, rtol=0.02)
    assert out['speed_source'] == '/joint_states' and out['method'] == 'polar-exact'
    assert len(out['width_ci_m']) == 2 and out['width_ci_m'][0] <= out['width_m']
    p = out['passes'][0]
    assert set(p) >= {'t_a', 't_d', 'tti_s', 'width_m'}
    assert 10.0 < p['t_a'] < p['t_d'] < 11.0
    assert_allclose(p['tti_s'], p['t_d'] - p['t_a'], rtol=1e-9)
    cart = json.loads(subprocess.run(
        [str(executable('spall-estimator')), 'estimate', '--bag', str(bag), '--json',
         '--method', 'cartesian', '--shaft-hz', '20.0'], capture_output=True, text=True,
        timeout=300).stdout)
    assert cart['speed_source'] == 'argument' and cart['tti_s'] == out['tti_s']
    assert cart['width_m'] < out['width_m']


def test_estimate_command_errors(tmp_path):
    result = subprocess.run([str(executable('spall-estimator')), 'estimate', '--bag',
                             str(tmp_path / 'none')], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2 and 'no bag at' in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    result = subprocess.run([str(executable('spall-estimator')), 'estimate', '--bag',
                             str(tmp_path / 'none'), '--impact-sharpness', '1.5'],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and '--impact-sharpness must lie in [0, 1]' in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_an_unvalidated_sample_rate_is_flagged():
    # validated from 25.6 kHz up (the detector works on the stream resampled to 51.2 kHz)
    assert 'low_sample_rate' in SpallEstimator(B, 20000.0, F).estimate().flags
    assert 'low_sample_rate' not in SpallEstimator(B, 25600.0, F).estimate().flags
    assert 'low_sample_rate' not in SpallEstimator(B, 51200.0, F).estimate().flags


def test_window_in_seconds_keeps_the_latest_passages():
    x = BearingSimulator(B, 2e-3, 20.0, F).read(int(1.0 * FS))
    est = SpallEstimator(B, FS, F, window_passes=100000, window_seconds=0.25)
    for k in range(0, len(x), 1024):
        est.process(x[k:k + 1024], k / FS, 20.0)
    t = [p.t_d for p in est.passes]
    # 0.25 s hold about 18 passages at the ball-pass frequency of 71.5 Hz
    assert t[-1] - t[0] <= 0.25 and len(t) == pytest.approx(0.25 * 71.5, abs=2)
    assert_allclose(est.estimate().width, 2e-3, rtol=0.01)
    with pytest.raises(ValueError, match='window_seconds'):
        SpallEstimator(B, FS, F, window_seconds=-1.0)


def test_no_below_bound_claim_while_a_stream_starts():
    # before the first passage of a 2 mm spall is found the de-stresses are already there;
    # only 20 ball-pass periods without a passage make them a dual-contact spall
    x = BearingSimulator(B, 2e-3, 20.0, F).read(int(0.5 * FS))
    est = SpallEstimator(B, FS, F)
    for k in range(0, len(x), 1024):
        est.process(x[k:k + 1024], k / FS, 20.0)
        flags = est.estimate().flags
        assert 'below_lower_bound' not in flags and 'flight_unresolved' not in flags
    assert_allclose(est.estimate().width, 2e-3, rtol=0.01)
    # a 0.2 mm spall under the 14.37 kg ring (bound 0.51 mm) never lets a ball fly
    x = BearingSimulator(B, 0.2e-3, 20.0, F).read(int(1.0 * FS))
    est = SpallEstimator(B, FS, F)
    for k in range(0, len(x), 1024):
        est.process(x[k:k + 1024], k / FS, 20.0)
    e = est.estimate()
    assert 'flight_unresolved' in e.flags and e.ci[0] <= 0.2e-3 <= e.ci[1] == e.width


def test_node_default_sharpness_is_the_detectors():
    from spall_estimator.detection.detector import DetectorSettings
    from spall_estimator.parameters import ESTIMATOR_DEFAULTS
    assert ESTIMATOR_DEFAULTS['detector.impact_sharpness'] == DetectorSettings.impact_sharpness


def test_a_load_change_rereads_the_window_like_a_fresh_start():
    # changing radial_load at run time recomputes every width of the window at the new
    # load, as if the estimator had run at that load from the start (and so does method)
    bearing = Bearing()
    sim = BearingSimulator(bearing, 2e-3, 20.0, bearing.inner_ring_weight, seed=3)
    frames = list(sim.frames(1024, 50))
    changed = SpallEstimator(bearing, FS, bearing.inner_ring_weight)
    fresh = SpallEstimator(bearing, FS, 400.0, method='cartesian')
    for frame in frames:
        changed.process(frame.samples, frame.t0, 20.0)
        fresh.process(frame.samples, frame.t0, 20.0)
    before = changed.estimate()
    revision = changed.revision
    changed.set_radial_load(400.0)
    assert changed.revision != revision
    changed.set_method('cartesian')
    after, expected = changed.estimate(), fresh.estimate()
    assert after.n_passes == expected.n_passes > 20
    assert_allclose([p.width for p in changed.passes], [p.width for p in fresh.passes],
                    rtol=1e-12)
    assert_allclose(after.width, expected.width, rtol=1e-12)
    # a heavier load presses the ball deeper: the same times mean another width
    assert abs(after.width / before.width - 1) > 1e-3


def test_a_frame_with_non_finite_samples_is_refused_and_changes_nothing():
    # a NaN would stay in the equaliser's and the filters' state and poison every later
    # frame: the frame is refused whole, before any state changes
    x = BearingSimulator(B, 2e-3, 20.0, F).read(int(0.5 * FS))
    clean = SpallEstimator(B, FS, F)
    hit = SpallEstimator(B, FS, F)
    for j, k in enumerate(range(0, x.size - 1023, 1024)):
        frame = x[k:k + 1024]
        clean.process(frame, k / FS, 20.0)
        if j == 10:
            for value in (np.nan, np.inf):
                bad = frame.copy()
                bad[100:103] = value
                with pytest.raises(ValueError, match='3 of 1024 samples are not finite'):
                    hit.process(bad, k / FS, 20.0)
        hit.process(frame, k / FS, 20.0)
    with pytest.raises(ValueError, match='one-dimensional'):
        hit.process(x[:2048].reshape(2, 1024), 0.0, 20.0)
    a, b = clean.estimate(), hit.estimate()
    assert a.n_passes == b.n_passes > 20
    assert a.width == b.width and a.ci == b.ci
