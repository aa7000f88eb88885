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

"""The installed ``spall-estimator`` command: theory subcommand, errors in one line."""

import json
import os
import subprocess
import sys

from conftest import executable
from numpy.testing import assert_allclose
import pytest


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(executable('spall-estimator')), *args], capture_output=True,
                          text=True, timeout=120)


def test_theory_json_polar_and_cartesian():
    polar = json.loads(run('theory', '--width', '0.002', '--json').stdout)
    assert polar['method'] == 'polar'
    assert_allclose(polar['tti_s'], 0.655e-3, atol=0.0005e-3)
    assert polar['shaft_hz'] == 20.0
    assert_allclose(polar['load_n'], 14.37 * 9.81, rtol=1e-6)
    assert_allclose(polar['delta_m'], 2.17e-6, rtol=1e-3)
    assert_allclose(polar['lower_bound_m'], 0.323e-3, atol=0.0005e-3)
    cart = json.loads(run('theory', '--width', '0.002', '--json', '--method',
                          'cartesian').stdout)
    assert_allclose(cart['tti_s'], 0.699e-3, atol=0.0005e-3)
    assert cart['methods']['polar']['tti_s'] == polar['tti_s']


def test_theory_from_time_inverts():
    out = json.loads(run('theory', '--tti', '0.000655', '--json').stdout)
    assert_allclose(out['width_m'], 2e-3, rtol=1e-3)
    # the heavier inner ring of Fig. 14a: the same time means a wider spall
    heavy = json.loads(run('theory', '--tti', '0.000655', '--load', str(110 * 9.81),
                           '--json').stdout)
    assert heavy['width_m'] > out['width_m']


def test_theory_table_lists_every_method():
    result = run('theory', '--width', '0.002')
    assert result.returncode == 0
    for method in ('polar', 'cartesian', 'cartesian-approx', 'reference', 'arc'):
        assert method in result.stdout


def test_module_entry_point():
    result = subprocess.run([sys.executable, '-m', 'spall_estimator', 'theory', '--width',
                             '0.002', '--json'], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0 and json.loads(result.stdout)['width_m'] == 0.002


@pytest.mark.parametrize('args, code, words', [
    (('theory', '--width', '0.0001'), 2, 'below the lower bound'),
    (('theory', '--width', 'wide'), 2, 'is not a number'),
    (('theory', '--width', '-1'), 2, 'must be a positive'),
    (('theory', '--tti', '1.0', '--method', 'cartesian'), 2, 'longest flight'),
    (('theory', '--width', '0.002', '--config', '/nonexistent.yaml'), 2, 'does not exist'),
    (('theory',), 2, 'one of the arguments --width --tti is required'),
    (('nonsense',), 2, 'invalid choice'),
])
def test_errors_are_one_line_without_traceback(args, code, words):
    result = run(*args)
    assert result.returncode == code
    assert words in result.stderr
    assert 'Traceback' not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1, result.stderr


@pytest.mark.parametrize('package', ['spall_estimator.cli', 'spall_estimator.nodes'])
def test_executables_ask_for_one_blas_thread_before_numpy_loads(package):
    # OpenBLAS reads its thread count once, when numpy loads it: the executables' packages
    # must set it first, and leave a count the user gave alone
    probe = (f'import os, sys; import {package}; '
             "print(os.environ['OPENBLAS_NUM_THREADS'], os.environ['OMP_NUM_THREADS'], "
             "'numpy' in sys.modules)")
    env = {k: v for k, v in os.environ.items()
           if k not in ('OPENBLAS_NUM_THREADS', 'OMP_NUM_THREADS', 'MKL_NUM_THREADS')}
    out = subprocess.run([sys.executable, '-c', probe], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out == ['1', '1', 'False']
    env['OPENBLAS_NUM_THREADS'] = '3'
    out = subprocess.run([sys.executable, '-c', probe], env=env, capture_output=True,
                         text=True, check=True).stdout.split()
    assert out == ['3', '1', 'False']
