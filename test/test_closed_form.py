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

"""The closed-form model (Eq. 1-14, 21-25, 45-46) against EQUATIONS.md and analytic cases."""

import math

import numpy as np
from numpy.testing import assert_allclose
import pytest
from scipy.integrate import solve_ivp
from spall_estimator.physics import closed_form as cf
from spall_estimator.physics.bearing import Bearing

B = Bearing()
F = 14.37 * 9.81
HZ = 20.0
WIDTHS = np.array([0.5e-3, 1e-3, 2e-3, 3e-3, 4.5e-3])


def test_check_values_of_equations_md():
    # every value printed in EQUATIONS.md, to half a unit of its last printed digit
    assert_allclose(cf.min_edge_acceleration(B, HZ) / 9.81, 38.6, atol=0.05)
    assert_allclose(cf.lower_bound(B, HZ, F), 0.323e-3, atol=0.0005e-3)
    assert_allclose(cf.tti_from_width(B, 2e-3, HZ, F, 'cartesian'), 0.699e-3, atol=0.0005e-3)
    assert_allclose(cf.tti_from_width(B, 2e-3, HZ, F, 'polar'), 0.655e-3, atol=0.0005e-3)
    # ... and the shaft angles of Fig. 14: about 0.028 pi and 0.026 pi
    angle_c = cf.tti_to_shaft_angle(cf.tti_from_width(B, 2e-3, HZ, F, 'cartesian'), HZ)
    angle_p = cf.tti_to_shaft_angle(cf.tti_from_width(B, 2e-3, HZ, F, 'polar'), HZ)
    assert_allclose(angle_c / math.pi, 0.028, atol=0.0005)
    assert_allclose(angle_p / math.pi, 0.026, atol=0.0005)


def test_disconnection_eq_4_to_7():
    kin = cf.kinematics(B, HZ, F)
    r, d, v = B.ball_radius, kin.delta, kin.tangential_speed
    t_dis = cf.disconnection_time(B, HZ, F)
    # Eq. 3: the deflection about the edge reaches zero exactly at t_dis
    delta_rot = d - (r - r * math.sqrt(1 - (v * t_dis / r) ** 2))
    assert abs(delta_rot) < 1e-15
    # Eq. 5 is Eq. 4 for R >> delta
    assert_allclose(cf.disconnection_time(B, HZ, F, exact=False), t_dis, rtol=d / r)
    pos, vel = kin.disconnection_state()
    # Eq. 6: at disconnection the centre is R - delta above the edge level ...
    assert_allclose(pos, [d - r, math.sqrt(2 * d * r)], rtol=1e-12)
    # ... and Eq. 7 is the derivative of Eq. 1 there (central difference)
    h = 1e-9

    def centre(t):
        return np.array([-math.sqrt(r * r - (v * t) ** 2), v * t])

    numeric = (centre(t_dis + h) - centre(t_dis - h)) / (2 * h)
    assert_allclose(numeric[0], vel[0], rtol=2 * d / r)
    assert_allclose(numeric[1], vel[1], rtol=1e-9)


@pytest.mark.parametrize('method', cf.METHODS)
def test_round_trip_width_time_width(method):
    # polar-exact releases the ball only when its whole approach is spent: its own bound
    # (about 0.47 mm here) lies above Eq. 14's, and narrower spalls give t = 0
    widths = WIDTHS[1:] if method == 'polar-exact' else WIDTHS
    t = cf.tti_from_width(B, widths, HZ, F, method)
    assert t.shape == widths.shape and np.all(np.diff(t) > 0) and np.all(t > 0)
    assert_allclose(cf.width_from_tti(B, t, HZ, F, method), widths, rtol=1e-9)


@pytest.mark.parametrize('method', ['cartesian', 'cartesian-approx'])
def test_zero_time_gives_the_lower_bound(method):
    # Eq. 14 is Eq. 10 or 11 at t_imp = 0 with R_RE >> delta
    kin = cf.kinematics(B, HZ, F)
    assert_allclose(cf.width_from_tti(B, 0.0, HZ, F, method), cf.lower_bound(B, HZ, F),
                    rtol=kin.delta / B.ball_radius)
    assert cf.width_from_tti(B, 0.0, HZ, F, 'polar') == cf.lower_bound(B, HZ, F)


def test_polar_solves_its_ode_and_impact_condition():
    kin = cf.kinematics(B, HZ, F)
    w = kin.cage_speed
    width = 2e-3
    psi_dis, r0, rdot0 = kin._polar_setup(width)
    # Eq. 24 is the solution of Eq. 22 with the initial values of Eq. 23
    sol = solve_ivp(lambda t, y: [y[1], y[0] * w * w + B.gravity * math.cos(w * t - psi_dis)],
                    (0, 2e-3), [r0, rdot0], rtol=1e-12, atol=1e-15, dense_output=True)
    for t in (0.0, 0.3e-3, 1e-3, 2e-3):
        assert_allclose(kin.polar_radius(t, width), sol.sol(t)[0], rtol=1e-11)
    # Eq. 25 holds at the returned time, and the gap is still open just before it
    t_imp = cf.tti_from_width(B, width, HZ, F, 'polar')
    r_or = B.outer_raceway_radius
    edge = np.array([width / 2, math.sqrt(r_or ** 2 - width ** 2 / 4)])

    def distance(t):
        r = kin.polar_radius(t, width)
        psi = w * t - psi_dis
        return np.hypot(*(edge - r * np.array([math.sin(psi), math.cos(psi)])))

    assert_allclose(distance(t_imp), B.ball_radius, rtol=1e-12)
    assert distance(0.99 * t_imp) > B.ball_radius


def test_polar_and_cartesian_agree_for_small_spalls_and_drift_apart():
    """
    Widths from the same time by Eq. 10 and Eq. 21-25.

    EQUATIONS.md's own 2 mm check values (0.699 ms and 0.655 ms) put the two
    widths 5% apart at 2 mm; the gap is 4.2% at 0.35 mm and 4.7% at 1 mm with
    these equations, so the bound below 1 mm is 5%, not the 2% issue 2 hoped for.
    """
    t = cf.tti_from_width(B, np.linspace(0.4e-3, 4.5e-3, 30), HZ, F, 'polar')
    polar = cf.width_from_tti(B, t, HZ, F, 'polar')
    cart = cf.width_from_tti(B, t, HZ, F, 'cartesian')
    rel = (polar - cart) / polar
    assert np.all(rel > 0)  # the Cartesian flight is slower: it needs a narrower spall
    assert np.all(rel[polar < 1e-3] < 0.05)
    assert np.all(np.diff(rel) > 0)  # they drift apart as the spall grows
    # at 2 mm the gap is the one the check values of EQUATIONS.md imply
    t2 = cf.tti_from_width(B, 2e-3, HZ, F, 'polar')
    assert_allclose(cf.width_from_tti(B, t2, HZ, F, 'cartesian'),
                    cf.width_from_tti(B, 0.655e-3, HZ, F, 'cartesian'), rtol=1e-3)


def test_load_sensitivity_and_weak_speed_dependence():
    # Fig. 14a: the time-to-impact of a 2 mm spall falls as the inner ring gets heavier
    for method in cf.LOAD_AWARE_METHODS:
        t = [cf.tti_from_width(B, 2e-3, HZ, m * 9.81, method) for m in (14.37, 40.0, 110.0)]
        assert t[0] > t[1] > t[2]
    # Fig. 14b: the shaft angle barely moves from 10 to 70 rps ...
    speeds = [10.0, 20.0, 40.0, 70.0]
    angles = [cf.tti_to_shaft_angle(cf.tti_from_width(B, 2e-3, s, F, 'polar'), s)
              for s in speeds]
    assert (max(angles) - min(angles)) / np.mean(angles) < 0.05
    # ... while the load-blind Eq. 12 does not see the load at all
    t12 = [cf.tti_from_width(B, 2e-3, HZ, m * 9.81, 'reference') for m in (14.37, 110.0)]
    assert t12[0] == t12[1]


def test_floor_time_eq_45_46():
    kin = cf.kinematics(B, HZ, F)
    d_floor = 0.2e-3
    t_d = cf.floor_time(B, HZ, F, depth=d_floor)
    # Eq. 45 holds at t_d
    assert_allclose(kin._h(t_d, approx=False), d_floor - B.ball_radius, rtol=1e-12)
    # Eq. 46 is the R >> delta form
    a = B.gravity + B.pitch_diameter * kin.cage_speed ** 2 / 2
    b = kin.cage_speed * B.pitch_diameter * math.sqrt(kin.delta / (2 * B.ball_radius))
    eq46 = (-b + math.sqrt(b * b + 2 * a * (d_floor - kin.delta))) / a
    assert_allclose(t_d, eq46, rtol=1e-3)
    limit = cf.floor_limit(B, HZ, F, depth=d_floor)
    assert_allclose(limit, cf.width_from_tti(B, t_d, HZ, F, 'cartesian'), rtol=1e-12)
    assert limit > cf.lower_bound(B, HZ, F)
    # a deeper spall lets a wider one be measured
    assert cf.floor_limit(B, HZ, F, depth=0.4e-3) > limit


def test_out_of_domain_errors_name_the_bound():
    lb = cf.lower_bound(B, HZ, F)
    with pytest.raises(ValueError, match=r'below the lower bound 0\.000322'):
        cf.tti_from_width(B, 0.5 * lb, HZ, F)
    with pytest.raises(ValueError, match='non-negative'):
        cf.width_from_tti(B, -1e-4, HZ, F)
    with pytest.raises(ValueError, match='longest flight'):
        cf.width_from_tti(B, 0.1, HZ, F, 'cartesian')
    with pytest.raises(ValueError, match='beyond the polar model'):
        cf.width_from_tti(B, 0.1, HZ, F, 'polar')
    with pytest.raises(ValueError, match='must exceed the deflection'):
        cf.floor_time(B, HZ, F, depth=1e-7)
    with pytest.raises(ValueError, match='unknown method'):
        cf.width_from_tti(B, 1e-3, HZ, F, 'guess')
    with pytest.raises(ValueError, match='shaft speed'):
        cf.width_from_tti(B, 1e-3, 0.0, F)


def test_scalars_in_scalars_out_arrays_keep_shape():
    assert isinstance(cf.tti_from_width(B, 2e-3, HZ, F), float)
    grid = np.array([[1e-3, 2e-3], [3e-3, 4e-3]])
    assert cf.tti_from_width(B, grid, HZ, F).shape == (2, 2)
