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

"""Hertz contact stiffness from the geometry: Table 1, the exact solution, the configs."""

import math

from numpy.testing import assert_allclose
import pytest
from spall_estimator.config import default_config_path, load_config
from spall_estimator.errors import ConfigError
from spall_estimator.physics import hertz
from spall_estimator.physics.bearing import Bearing

TABLE1_TEXT = default_config_path().read_text()
TABLE1 = Bearing()


def _stiffness(race, function=hertz.contact_stiffness, **change):
    b = {'ball_diameter': TABLE1.ball_diameter, 'pitch_diameter': TABLE1.pitch_diameter,
         'groove_curvature': getattr(TABLE1, f'{race}_curvature'),
         'elastic_modulus': TABLE1.elastic_modulus, 'poisson_ratio': 0.3, 'raceway': race}
    b.update(change)
    return function(**b)


def test_table1_geometry_gives_its_own_stiffnesses():
    # Table 1: k_RE-i = 3.25e10 and k_RE-o = 2.84e10 N/m^1.5
    assert_allclose(_stiffness('inner'), 3.25e10, rtol=0.03)
    assert_allclose(_stiffness('outer'), 2.84e10, rtol=0.03)


@pytest.mark.parametrize('race', hertz.RACEWAYS)
@pytest.mark.parametrize('curvature', [0.515, 0.52, 0.53, 0.54, 0.57, 0.6])
def test_closed_forms_match_the_exact_hertz_solution(race, curvature):
    # the closed forms follow the exact ellipticity and elliptic integrals to 2.5% over
    # deep-groove geometries (groove curvature 0.515 and up: R_y/R_x below 45); for the
    # ultra-conformal grooves (0.505-0.51) they are 4-7% stiff (see the module docstring)
    approx = _stiffness(race, groove_curvature=curvature)
    exact = _stiffness(race, hertz.exact_contact_stiffness, groove_curvature=curvature)
    assert_allclose(approx, exact, rtol=0.03)


def test_circular_contact_is_the_classical_hertz_sphere():
    # kappa = 1 and both integrals pi/2: two spheres of effective radius R touch with
    # F = (4/3) E* sqrt(R) d^1.5, 1/E* = 2 (1 - nu^2)/E (Johnson, Contact Mechanics, 4.2)
    # (Hamrock's R is half of the classical one: 1/R = 1/R_x + 1/R_y)
    e, nu, r = 208e9, 0.3, 0.004
    e_star = e / (2.0 * (1.0 - nu ** 2))
    k = hertz._stiffness(r, r, 1.0, math.pi / 2, math.pi / 2, e, nu)
    assert_allclose(k, 4.0 / 3.0 * e_star * math.sqrt(r), rtol=1e-12)


def test_stiffness_scales_as_the_theory_says():
    # K is proportional to E / (1 - nu^2) and to sqrt(size) at a fixed shape
    k = _stiffness('outer')
    assert_allclose(_stiffness('outer', elastic_modulus=2 * TABLE1.elastic_modulus), 2 * k,
                    rtol=1e-12)
    assert_allclose(_stiffness('outer', poisson_ratio=0.0), k * (1 - 0.09), rtol=1e-12)
    big = _stiffness('outer', ball_diameter=4 * TABLE1.ball_diameter,
                     pitch_diameter=4 * TABLE1.pitch_diameter)
    assert_allclose(big, 2 * k, rtol=1e-12)


def test_ball_mass_is_a_solid_steel_ball():
    assert_allclose(hertz.ball_mass(0.012, 7850.0), 7850.0 * math.pi * 0.012 ** 3 / 6,
                    rtol=1e-15)


@pytest.mark.parametrize('change, message', [
    ({'groove_curvature': 0.5}, 'groove curvature'),
    ({'poisson_ratio': 0.5}, 'poisson_ratio'),
    ({'ball_diameter': 0.07}, 'must be smaller than'),
    ({'raceway': 'middle'}, 'raceway'),
])
def test_non_physical_geometry_is_refused(change, message):
    with pytest.raises(ValueError, match=message):
        _stiffness('inner', **change)


def _without(*keys):
    lines = [line for line in TABLE1_TEXT.splitlines()
             if not any(line.strip().startswith(k + ':') for k in keys)]
    return '\n'.join(lines) + '\n'


def test_config_without_stiffnesses_derives_them(tmp_path):
    path = tmp_path / 'geometry.yaml'
    path.write_text(_without('inner_contact_stiffness', 'outer_contact_stiffness',
                             'ball_mass', 'poisson_ratio'))
    cfg = load_config(path)
    assert set(cfg.derived) == {'bearing.inner_contact_stiffness',
                                'bearing.outer_contact_stiffness', 'bearing.ball_mass',
                                'bearing.poisson_ratio'}
    assert_allclose(cfg.bearing.inner_contact_stiffness, _stiffness('inner'), rtol=1e-12)
    assert_allclose(cfg.bearing.outer_contact_stiffness, _stiffness('outer'), rtol=1e-12)
    assert_allclose(cfg.bearing.ball_mass, hertz.ball_mass(0.012, 7850.0), rtol=1e-12)
    # explicitly given values still win
    table = load_config()
    assert table.derived == ()
    assert table.bearing.inner_contact_stiffness == 3.25e10


def test_config_with_a_softer_steel_derives_softer_contacts(tmp_path):
    path = tmp_path / 'geometry.yaml'
    text = _without('inner_contact_stiffness', 'outer_contact_stiffness')
    path.write_text(text.replace('poisson_ratio: 0.3', 'poisson_ratio: 0.25'))
    cfg = load_config(path)
    assert_allclose(cfg.bearing.outer_contact_stiffness,
                    _stiffness('outer', poisson_ratio=0.25), rtol=1e-12)
    path.write_text(text.replace('poisson_ratio: 0.3', 'poisson_ratio: 0.6'))
    with pytest.raises(ConfigError, match="'bearing.poisson_ratio' = 0.6 is out of range"):
        load_config(path)


@pytest.mark.parametrize('name, balls, ball_in, pitch_in', [
    ('cwru_6205.yaml', 9, 0.3126, 1.537),
    ('cwru_6203.yaml', 8, 0.2656, 1.122),
])
def test_shipped_case_western_bearings(name, balls, ball_in, pitch_in):
    cfg = load_config(default_config_path().parent / name)
    b = cfg.bearing
    assert b.n_balls == balls
    assert_allclose(b.ball_diameter, ball_in * 0.0254, rtol=1e-9)
    assert_allclose(b.pitch_diameter, pitch_in * 0.0254, rtol=1e-9)
    assert 'bearing.inner_contact_stiffness' in cfg.derived
    # the published ball-pass frequency factor of the outer race
    published = {9: (0.39828, 3.5848, 5.4152, 4.7135), 8: (0.3817, 3.0530, 4.9469, 3.9874)}
    ftf, bpfo, bpfi, twice_bsf = published[balls]
    f = b.characteristic_frequencies(1.0)
    assert_allclose(b.ball_pass_frequency_outer(1.0), bpfo, rtol=1e-4)
    assert_allclose([f['ftf'], f['bpfo'], f['bpfi'], 2 * f['bsf']],
                    [ftf, bpfo, bpfi, twice_bsf], rtol=3e-4)
    # smaller balls than Table 1's 12 mm make softer contacts, roughly as sqrt(size)
    ratio = math.sqrt(b.ball_diameter / TABLE1.ball_diameter)
    assert 0.8 * ratio < b.outer_contact_stiffness / _stiffness('outer') < 1.2 * ratio
