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

"""Bearing description and derived quantities against EQUATIONS.md and Eq. 15-16, 49-53."""

import math

import numpy as np
from numpy.testing import assert_allclose
import pytest
from spall_estimator.errors import ConfigError
from spall_estimator.physics.bearing import Bearing

TABLE1 = Bearing()


def test_table1_values_match_the_paper(table1):
    b = table1.bearing
    assert b == TABLE1, 'config/table1.yaml and the Bearing defaults must agree'
    assert (b.pitch_diameter, b.ball_diameter, b.n_balls) == (0.06, 0.012, 9)
    assert (b.inner_contact_stiffness, b.outer_contact_stiffness) == (3.25e10, 2.84e10)
    assert (b.ball_mass, b.inner_mass, b.outer_mass) == (6.5e-3, 14.37, 9.5)
    assert (b.clearance, b.edge_radius, b.contact_exponent) == (1.5e-5, 6e-6, 1.5)
    assert table1.shaft_speed == 20.0
    assert_allclose(table1.radial_load, 14.37 * 9.81, rtol=1e-6)


def test_cage_speed_and_bpfo():
    # EQUATIONS.md: omega_c = 50.27 rad/s at 20 rps
    assert_allclose(TABLE1.cage_speed(20.0), 50.27, atol=0.005)
    # BPFO = N/2 f (1 - d/D) = 9/2 * 20 * 0.8 = 72 Hz exactly
    assert_allclose(TABLE1.ball_pass_frequency_outer(20.0), 72.0, rtol=1e-12)


def test_equivalent_stiffness():
    # closed form for n = 1.5: k_e = (k_i^-2/3 + k_o^-2/3)^-3/2
    expected = (3.25e10 ** (-2 / 3) + 2.84e10 ** (-2 / 3)) ** -1.5
    assert_allclose(TABLE1.equivalent_stiffness, expected, rtol=1e-12)
    assert_allclose(TABLE1.equivalent_stiffness, 1.07e10, rtol=0.005)  # 3 digits in the doc


def test_load_distribution_check_values_and_balance():
    dist = TABLE1.load_distribution(TABLE1.inner_ring_weight)
    assert_allclose(dist.ring_approach, 12.04e-6, rtol=1e-3)
    assert_allclose(dist.central_inner_deflection, 2.17e-6, rtol=1e-3)
    # Eq. 16 balances the load exactly, and only the balls of Eq. 15 with delta > 0 carry it
    assert_allclose(np.sum(dist.loads * np.cos(dist.azimuths)), TABLE1.inner_ring_weight,
                    rtol=1e-12)
    eq15 = dist.ring_approach * np.cos(dist.azimuths) - TABLE1.clearance / 2
    assert_allclose(dist.deflections, np.clip(eq15, 0, None), rtol=0, atol=1e-18)
    assert np.count_nonzero(dist.loads) == 3  # the three loaded balls of Fig. 8
    # the two contacts of the central ball are in series: same force, deflections add up
    k_i, k_o = TABLE1.inner_contact_stiffness, TABLE1.outer_contact_stiffness
    assert_allclose(k_i * dist.central_inner_deflection ** 1.5, dist.central_load, rtol=1e-9)
    assert_allclose(k_o * dist.central_outer_deflection ** 1.5, dist.central_load, rtol=1e-9)
    assert_allclose(dist.central_inner_deflection + dist.central_outer_deflection,
                    dist.deflections[0], rtol=1e-12)


@pytest.mark.parametrize('load', [50.0, 140.9697, 392.4, 1079.1, 1e4])
def test_load_distribution_any_load(load):
    dist = TABLE1.load_distribution(load)
    assert_allclose(np.sum(dist.loads * np.cos(dist.azimuths)), load, rtol=1e-12)


def test_deflection_grows_with_load():
    deltas = [TABLE1.load_distribution(m * 9.81).central_inner_deflection
              for m in (14.37, 40.0, 110.0)]
    assert deltas[0] < deltas[1] < deltas[2]


def test_contact_damping_eq_49_53():
    load = TABLE1.inner_ring_weight
    dist = TABLE1.load_distribution(load)
    on = dist.deflections > 0
    k_bearing = 1.5 * TABLE1.equivalent_stiffness * np.sum(
        dist.deflections[on] ** 0.5 * np.cos(dist.azimuths[on]) ** 2)
    # K is the derivative of the radial force with respect to the ring approach (Eq. 50)
    h = 1e-10

    def force(dr):
        d = np.clip(dr * np.cos(dist.azimuths) - TABLE1.clearance / 2, 0, None)
        return np.sum(TABLE1.equivalent_stiffness * d ** 1.5 * np.cos(dist.azimuths))

    numeric = (force(dist.ring_approach + h) - force(dist.ring_approach - h)) / (2 * h)
    assert_allclose(TABLE1.radial_stiffness(load), k_bearing, rtol=1e-12)
    assert_allclose(numeric, k_bearing, rtol=1e-4)
    c = TABLE1.contact_damping(load)
    # c_B = c_RE sum cos^2 = 2 c sum cos^2 = factor * K   (Eq. 49, 51, 52)
    assert_allclose(2 * c * np.sum(np.cos(dist.azimuths[on]) ** 2),
                    TABLE1.damping_factor * k_bearing, rtol=1e-12)


def test_wave_speed_and_plastic_threshold():
    assert_allclose(TABLE1.wave_speed, math.sqrt(208e9 / 7850), rtol=1e-12)
    assert_allclose(TABLE1.plastic_impact_speed, 1e-5 * math.sqrt(208e9 / 7850), rtol=1e-12)


@pytest.mark.parametrize('kwargs, key', [
    ({'ball_mass': -1.0}, 'bearing.ball_mass'),
    ({'ball_diameter': 0.07}, 'bearing.ball_diameter'),
    ({'n_balls': 2}, 'bearing.n_balls'),
    ({'n_balls': 30}, 'bearing.n_balls'),
    ({'spall_depth': 0.0}, 'spall.depth'),
    ({'restitution': 1.5}, 'bearing.restitution'),
    ({'gravity': float('nan')}, 'bearing.gravity'),
])
def test_non_physical_bearing_is_rejected(kwargs, key):
    with pytest.raises(ConfigError, match=key.replace('.', r'\.')):
        Bearing(**kwargs)


def test_bearing_is_immutable():
    with pytest.raises(AttributeError):
        TABLE1.ball_mass = 1.0


def test_bad_load_is_rejected():
    for load in (0.0, -1.0, float('inf')):
        with pytest.raises(ValueError, match='radial load'):
            TABLE1.load_distribution(load)
