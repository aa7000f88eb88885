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

"""The ``bearing`` command and the lazily imported command line."""

import json
import subprocess
import sys

from conftest import executable, REPO
from numpy.testing import assert_allclose
from spall_estimator.physics import closed_form as cf
from spall_estimator.physics import hertz
from spall_estimator.physics.bearing import Bearing


def _bearing(*extra):
    result = subprocess.run([str(executable('spall-estimator')), 'bearing', '--json', *extra],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_table1_values_given_and_derived():
    out = _bearing()
    b = Bearing()
    assert out['derived'] == []
    assert out['inner_contact_stiffness'] == 3.25e10 and out['ball_mass'] == 0.0065
    assert out['poisson_ratio'] == 0.3 and out['units']['inner_contact_stiffness'] == 'N/m^1.5'
    assert_allclose(out['equivalent_contact_stiffness'], b.equivalent_stiffness, rtol=1e-12)
    # Eq. 16 by hand: k_e = (k_i^(-2/3) + k_o^(-2/3))^(-3/2)
    assert_allclose(out['equivalent_contact_stiffness'],
                    (3.25e10 ** (-2 / 3) + 2.84e10 ** (-2 / 3)) ** -1.5, rtol=1e-12)
    assert_allclose(out['inner_contact_stiffness_from_geometry'], 3.25e10, rtol=0.03)
    # BPFO of Table 1 at 20 Hz: 9/2 * 20 * (1 - 12/60) = 72 Hz
    assert_allclose(out['bpfo_hz'], 72.0, rtol=1e-12)
    assert_allclose(out['ftf_hz'], 8.0, rtol=1e-12)
    kin = cf.kinematics(b, 20.0, out['radial_load'])
    assert_allclose(out['lower_bound_m'], kin.lower_bound(), rtol=1e-12)
    assert_allclose(out['floor_limit_m'], cf.floor_limit(b, 20.0, out['radial_load']),
                    rtol=1e-12)


def test_a_geometry_only_bearing_says_what_was_derived():
    out = _bearing('--config', str(REPO / 'config' / 'cwru_6203.yaml'), '--shaft-hz', '30.0')
    assert set(out['derived']) == {'inner_contact_stiffness', 'outer_contact_stiffness',
                                   'ball_mass'}
    assert out['inner_contact_stiffness'] == out['inner_contact_stiffness_from_geometry']
    assert_allclose(out['outer_contact_stiffness'], hertz.contact_stiffness(
        out['ball_diameter'], out['pitch_diameter'], 0.53, 2.08e11, 0.3, 'outer'), rtol=1e-12)
    assert_allclose(out['bpfo_hz'], 3.0530 * 30.0, rtol=1e-4)
    text = subprocess.run([str(executable('spall-estimator')), 'bearing', '--config',
                           str(REPO / 'config' / 'cwru_6203.yaml')],
                          capture_output=True, text=True, timeout=120).stdout
    assert 'bearing.ball_mass' in text and '(derived)' in text and 'N/m^1.5' in text


def test_help_and_theory_import_no_heavy_modules():
    # --help imports no numpy at all; theory and bearing no numba, rosbags or scipy.optimize
    probe = ('import sys, io, contextlib\n'
             'from spall_estimator.cli.main import main\n'
             'args = sys.argv[1:]\n'
             'with contextlib.redirect_stdout(io.StringIO()):\n'
             '    try:\n'
             '        main(args)\n'
             '    except SystemExit:\n'
             '        pass\n'
             'heavy = ("numpy", "numba", "rosbags", "scipy.optimize", "scipy.signal", "rclpy")\n'
             'print(" ".join(m for m in heavy if m in sys.modules))\n')
    for args, allowed in ((['--help'], ''), (['theory', '--width', '0.002'], 'numpy'),
                          (['bearing'], 'numpy')):
        result = subprocess.run([sys.executable, '-c', probe, *args], capture_output=True,
                                text=True, timeout=120)
        assert result.returncode == 0, result.stderr
        assert result.stdout.strip() == allowed, (args, result.stdout)
