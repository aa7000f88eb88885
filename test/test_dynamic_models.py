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

"""The general dynamic model (Sect. 3) and the reduced model (Sect. 2.3) against the paper."""

import math

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy.signal import welch
from spall_estimator.physics import closed_form as cf
from spall_estimator.physics.bearing import Bearing
from spall_estimator.physics.general_model import GeneralModel
from spall_estimator.physics.reduced_model import passage
from spall_estimator.reproduction.passage import simulate_first_passage
from spall_estimator.simulation.sensor import Resonance, SensorOptions
from spall_estimator.simulation.simulator import BearingSimulator

B = Bearing()
F = B.inner_ring_weight
FS = 51200.0


def parabolic(x, i):
    """Sub-sample position and height of the extreme at sample i."""
    y0, y1, y2 = x[i - 1], x[i], x[i + 1]
    d = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    return i + d, y1 - 0.25 * (y0 - y2) * d


def first_passage(bearing=B, width=2e-3, shaft_hz=20.0, load=F, **kwargs):
    """
    Simulate until the first ball has passed the spall; measure A and D on the output.

    A is the de-stress maximum between the ball's arrival at the leading edge and the
    impact, D the first impact's minimum; both are windowed by the model's own events
    (truth), so this measures the model, not a detector.
    """
    timing, x, events = simulate_first_passage(width, bearing.inner_mass, shaft_hz, load,
                                               bearing, FS, **kwargs)
    out = {'x': x, 'events': events, 'kinds': [e.kind for e in events]}
    if math.isnan(timing.t_c):
        return out
    out.update(t_a=timing.t_a, t_d=timing.t_d, peak_a=timing.peak_a, peak_d=timing.peak_d,
               t_c=timing.t_c, t_b=None if math.isnan(timing.t_b) else timing.t_b)
    return out


@pytest.fixture(scope='module')
def table1_2mm():
    return first_passage()


def test_one_passage_shows_a_b_c_d_in_order(table1_2mm):
    p = table1_2mm
    assert p['kinds'][:4] == ['entry', 'disconnect', 'impact', 'model']
    assert p['t_a'] < p['t_c'] < p['t_d']
    assert p['t_a'] <= p['t_b'] + 1.0 / FS  # A and B nearly coincide (Sect. 2.4)
    assert abs(p['t_b'] - p['t_a']) < 20e-6
    assert p['peak_a'] > 0 > p['peak_d']    # de-stress up, impact down (Fig. 12)
    # the de-stress: the central ball's load leaves the outer ring. Through the pedestal's
    # damper (m_o/c_o = 95 us, comparable to t_dis = 107 us) the peak stays below F_c/m_o;
    # Eq. 26 driven by Eq. 29 (the reduced model) gives the same peak within 15%.
    f_central = B.load_distribution(F).central_load
    assert 0.5 * f_central / B.outer_mass < p['peak_a'] < f_central / B.outer_mass
    red = passage(B, 20.0, F, 2e-3, duration=2e-3)
    assert_allclose(p['peak_a'], red.acceleration.max(), rtol=0.15)


def test_paper_step_and_halving_converge(table1_2mm):
    base = table1_2mm
    half = first_passage(n_sub=16, n_coarse=2)
    paper = first_passage(n_sub=82, n_coarse=10)  # 5.95e-8 s, the paper's 2^-24 s = 5.96e-8
    for run in (half, paper):
        assert_allclose(run['t_d'] - run['t_a'], base['t_d'] - base['t_a'], rtol=0.005)
        assert_allclose(run['peak_d'], base['peak_d'], rtol=0.005)
        assert_allclose(run['peak_a'], base['peak_a'], rtol=0.005)


def test_the_general_model_at_25600_hz_stays_bounded():
    """
    At 25.6 kHz a cell takes two coarse steps and the multi-rate cells are off.

    Their other balls drift a whole cell between kicks, too long a step there: the
    stream diverged within 10 ms (3 mm, 110 kg, 40 rps). It is now the all-fine one.
    """
    bearing = Bearing(inner_mass=110.0)
    runs = []
    for multirate in (True, False):
        sim = BearingSimulator(bearing, 3e-3, 40.0, 110.0 * bearing.gravity,
                               sample_rate=25600.0)
        sim._model.multirate = multirate
        runs.append(sim.read(int(0.05 * 25600)))
    assert np.all(np.isfinite(runs[0]))
    assert np.abs(runs[0]).max() < 100.0  # m/s^2; the 51.2 kHz stream peaks at about 55
    assert_allclose(runs[0], runs[1], rtol=0, atol=1e-9)


@pytest.mark.parametrize('width, mass, shaft_hz', [(2e-3, 14.37, 20.0), (3e-3, 110.0, 10.0),
                                                   (1e-3, 40.0, 40.0)])
def test_multirate_stepping_keeps_the_events(width, mass, shaft_hz):
    """
    Multi-rate cells (issue 17) against every ball on the fine step.

    Over several passages, each impact (C) starts at the same time within 0.1% of its
    flight (B to C), its peak force (D) is the same within 1%, and the output's rms
    within 0.5%; the heavy ring at 10 rps is the case where leaving the neighbours
    of the ball at the spall on the coarse step changed the first impact by 30%.
    """
    bearing = Bearing(inner_mass=mass)
    runs = []
    for multirate in (True, False):
        model = GeneralModel(bearing, shaft_hz, mass * bearing.gravity, width,
                             multirate=multirate)
        x = model.run(int(0.12 * 204800))
        runs.append((x, model.drain_events(), model.fine_fraction))
    (x_m, ev_m, fine_m), (x_f, ev_f, fine_f) = runs
    assert fine_m < fine_f  # the free flights were stepped coarsely

    def timeline(events):
        out, b_time = [], {}
        for e in events:
            if e.kind == 'disconnect':
                b_time[e.ball] = e.time
            elif e.kind == 'impact' and e.ball in b_time:
                out.append((e.ball, b_time.pop(e.ball), e.time))
        peaks = [e.value for e in events if e.kind == 'peak']
        return out, peaks

    flights_m, peaks_m = timeline(ev_m)
    flights_f, peaks_f = timeline(ev_f)
    assert len(flights_m) == len(flights_f) >= 3
    for (ball_m, b_m, c_m), (ball_f, b_f, c_f) in zip(flights_m, flights_f):
        assert ball_m == ball_f
        assert abs(c_m - c_f) < 1e-3 * (c_f - b_f)
    assert len(peaks_m) == len(peaks_f)
    assert_allclose(peaks_m, peaks_f, rtol=0.01)
    assert_allclose(np.std(x_m), np.std(x_f), rtol=0.005)


@pytest.fixture(scope='module')
def fig13():
    return {w: first_passage(width=w) for w in (1e-3, 2e-3, 3e-3, 4e-3)}


@pytest.mark.parametrize('width', [1e-3, 2e-3, 3e-3, 4e-3])
def test_flight_matches_the_polar_time_to_impact(fig13, width):
    """
    Fig. 13: the general model against the closed form.

    B to C, the model's own disconnection-to-impact time, matches ``polar-exact``
    (Eq. 22-25 with the model's geometry and release) within 2%. Eq. 21 reads the
    leading edge flat and is 9-13% longer (README); A to D adds the small, stable
    offset of the A-B and C-D segments.
    """
    p = fig13[width]
    t_exact = cf.tti_from_width(B, width, 20.0, F, 'polar-exact')
    assert abs((p['t_c'] - p['t_b']) / t_exact - 1.0) < 0.02
    offset = (p['t_d'] - p['t_a']) - t_exact
    assert 10e-6 < offset < 35e-6
    if width >= 2e-3:  # at 1 mm the offset is 14% of the flight
        assert abs((p['t_d'] - p['t_a']) / t_exact - 1.0) < 0.05


def test_offset_is_stable(fig13):
    offsets = [(p['t_d'] - p['t_a']) - cf.tti_from_width(B, w, 20.0, F, 'polar-exact')
               for w, p in fig13.items()]
    assert max(offsets) - min(offsets) < 10e-6


def test_load_and_speed_sensitivity():
    # Fig. 14a: heavier inner rings (radial load m_i g) give shorter flights
    angles = []
    for mass in (14.37, 40.0, 110.0):
        bearing = Bearing(inner_mass=mass)
        p = first_passage(bearing=bearing, load=mass * 9.81)
        angles.append(p['t_d'] - p['t_a'])
        closed = cf.tti_from_width(bearing, 2e-3, 20.0, mass * 9.81, 'polar-exact')
        assert abs((p['t_c'] - p['t_b']) / closed - 1.0) < 0.03
    assert angles[0] > angles[1] > angles[2]
    # Fig. 14b: the shaft angle barely moves from 10 to 40 rps. The closed form moves a few
    # per cent; the A-B and C-D segments are nearly constant in time, so they add angle as
    # the speed grows (the paper's general model rises about 10% from 10 to 70 rps)
    turn = []
    for hz in (10.0, 40.0):
        p = first_passage(shaft_hz=hz)
        turn.append((p['t_d'] - p['t_a']) * 2 * math.pi * hz)
        closed = cf.tti_from_width(B, 2e-3, hz, F, 'polar-exact')
        assert abs((p['t_c'] - p['t_b']) / closed - 1.0) < 0.03
    assert abs(turn[0] / turn[1] - 1.0) < 0.08


def test_narrow_spall_keeps_dual_contact():
    lb = cf.lower_bound(B, 20.0, F)
    p = first_passage(width=0.8 * lb)
    # the ball meets the trailing edge while it still rolls on the inner race and the
    # leading edge: it never leaves both raceways
    assert 'entry' in p['kinds'] and 'impact' in p['kinds']
    assert 'disconnect' not in p['kinds']
    # a spall wider than the bound lets it go
    assert 'disconnect' in first_passage(width=3 * lb)['kinds']


def test_shallow_spall_meets_the_floor():
    # Sect. 2.5: a 2 mm spall needs ~0.59 ms of flight; 20 um of depth is reached first
    shallow = Bearing(spall_depth=20e-6)
    flight = cf.tti_from_width(shallow, 2e-3, 20.0, F, 'polar-exact')
    assert cf.floor_time(shallow, 20.0, F) < flight
    p = first_passage(bearing=shallow)
    assert 'floor' in p['kinds']
    assert p['kinds'].index('floor') < p['kinds'].index('impact')
    # the default 0.5 mm floor is never touched by a 2 mm spall
    assert 'floor' not in first_passage()['kinds']


def test_impact_model_follows_the_speed_threshold(table1_2mm):
    # Love's limit 1e-5 c_0 is about 0.051 m/s; a 2 mm spall is struck faster: plastic
    impact = next(e for e in table1_2mm['events'] if e.kind == 'impact')
    model = next(e for e in table1_2mm['events'] if e.kind == 'model')
    assert impact.value > B.plastic_impact_speed and model.value == 2.0
    # at 5 rps a 0.6 mm spall is struck at about 0.03 m/s: elastic
    p = first_passage(width=0.6e-3, shaft_hz=5.0)
    impact = next(e for e in p['events'] if e.kind == 'impact')
    model = next(e for e in p['events'] if e.kind == 'model')
    assert impact.value < B.plastic_impact_speed and model.value == 1.0


def test_reduced_and_general_agree(table1_2mm):
    red = BearingSimulator(B, 2e-3, 20.0, F, model='reduced')
    period = 1.0 / B.ball_pass_frequency_outer(20.0)
    x = red.read(int(1.6 * period * FS))
    # the reduced passage starts where the general model's ball 0 meets the edge; the
    # reduced model flies the polar-exact time
    win = np.flatnonzero(np.arange(len(x)) / FS < table1_2mm['t_c'])
    i_a = win[np.argmax(x[win])]
    i_d = np.argmin(x[:int(1.05 * period * FS)])
    ad = (parabolic(x, i_d)[0] - parabolic(x, i_a)[0]) / FS
    assert_allclose(ad, table1_2mm['t_d'] - table1_2mm['t_a'], rtol=0.05)


def test_spall_free_start_is_static_equilibrium():
    model = GeneralModel(B, 20.0, F, 0.0)
    # Eq. 16 and 30: the balls carry the load and the pedestal the whole weight
    inner, outer = model.ring_forces()
    assert_allclose(inner[1], F, rtol=1e-9)
    assert abs(inner[0]) < 1e-6 * F
    sim = BearingSimulator(B, 0.0, 20.0, F)
    start = sim.read(1024)
    later = sim.read(int(FS))
    # no start-up transient: the first 20 ms are as quiet as the second that follows
    assert np.sqrt(np.mean(start ** 2)) < 2.0 * np.sqrt(np.mean(later ** 2)) + 1e-3
    # the time-averaged ball forces on the inner ring balance the load to 0.1%
    forces = []
    for _ in range(400):
        model.run(97)
        forces.append(model.ring_forces()[0])
    mean = np.mean(forces, axis=0)
    assert_allclose(mean[1], F, rtol=1e-3)
    assert abs(mean[0]) < 1e-3 * F


def test_streaming_is_exact_and_deterministic():
    sim_a = BearingSimulator(B, 2e-3, 20.0, F)
    sim_b = BearingSimulator(B, 2e-3, 20.0, F)
    whole = sim_a.read(6000)
    parts = np.concatenate([f.samples for f in sim_b.frames(1000, 6)])
    # frame boundaries change at most the rounding of the decimator's sums
    assert_allclose(parts, whole, rtol=1e-12, atol=1e-12)
    # the same calls give the same numbers, noise included
    noisy = [BearingSimulator(B, 2e-3, 20.0, F, sensor=SensorOptions(noise_std=1.0),
                              seed=7).read(3000) for _ in range(2)]
    assert np.array_equal(noisy[0], noisy[1])
    frames = list(BearingSimulator(B, 2e-3, 20.0, F).frames(256, 3))
    assert [f.seq for f in frames] == [0, 1, 2]
    assert_allclose([f.t0 for f in frames], [0.0, 256 / FS, 512 / FS], rtol=1e-12)


def test_sensor_options():
    base = BearingSimulator(B, 2e-3, 20.0, F).read(20000)
    noisy = BearingSimulator(B, 2e-3, 20.0, F, sensor=SensorOptions(noise_std=0.5, offset=0.2),
                             seed=3).read(20000)
    extra = noisy - base
    assert_allclose(np.mean(extra), 0.2, atol=0.02)
    assert_allclose(np.std(extra), 0.5, rtol=0.03)
    # the resonance's gain at its natural frequency is the base-excitation transmissibility
    fs, fn, zeta = 204800.0, 8000.0, 0.05
    res = Resonance(fs, fn, zeta)
    t = np.arange(int(0.05 * fs)) / fs
    y = res.process(np.sin(2 * np.pi * fn * t))
    gain = np.max(np.abs(y[len(y) // 2:]))
    assert_allclose(gain, math.sqrt(1 + (2 * zeta) ** 2) / (2 * zeta), rtol=0.02)
    sensor = SensorOptions(resonance_hz=fn, resonance_damping=zeta)
    ringing = BearingSimulator(B, 2e-3, 20.0, F, sensor=sensor)
    f, p_ring = welch(ringing.read(20000), fs=FS, nperseg=2048)
    _, p_base = welch(base, fs=FS, nperseg=2048)
    band = (f > 0.9 * fn) & (f < 1.1 * fn)
    assert np.sum(p_ring[band]) > 20.0 * np.sum(p_base[band])


def test_memory_stays_bounded():
    sim = BearingSimulator(B, 2e-3, 20.0, F)
    for _ in sim.frames(51200, 3):
        pass
    sizes = (len(sim._decimator._buf), sim._model._ev_kind.shape[0])
    for _ in sim.frames(51200, 3):
        pass
    assert (len(sim._decimator._buf), sim._model._ev_kind.shape[0]) == sizes
    red = BearingSimulator(B, 2e-3, 20.0, F, model='reduced')
    for _ in red.frames(51200, 3):
        pass
    assert len(red._model._passages) <= 8


def test_any_output_rate_keeps_the_validated_steps():
    """At 25600 Hz the 110 kg ring's contacts once went unstable (NaN) at one step a cell."""
    bearing = Bearing(inner_mass=110.0)
    load = 110.0 * bearing.gravity
    events = {}
    for fs in (25600.0, 51200.0):
        sim = BearingSimulator(bearing, 1.5e-3, 20.0, load, sample_rate=fs)
        x = sim.read(int(0.1 * fs))
        assert np.all(np.isfinite(x)) and np.abs(x).max() < 1e3
        events[fs] = [(e.kind, e.ball, e.time) for e in sim.drain_events()
                      if e.kind in ('disconnect', 'impact')]
    # the same steps give the same physics: the events agree to a fraction of a step
    assert [e[:2] for e in events[25600.0]] == [e[:2] for e in events[51200.0]]
    assert_allclose([e[2] for e in events[25600.0]], [e[2] for e in events[51200.0]],
                    rtol=0, atol=2e-6)
