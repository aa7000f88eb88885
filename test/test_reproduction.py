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

"""Reproduction, reports and sweeps: files are written, numbers follow the models, Dask agrees."""

import csv
import math
import subprocess

from conftest import executable, simulate_bag
import pytest
from spall_estimator.reproduction import figures
from spall_estimator.reproduction.passage import measure_first_passage


def run_cli(*args):
    return subprocess.run([str(executable('spall-estimator')), *args], capture_output=True,
                          text=True, timeout=900)


def read_csv(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_reproduce_figure_12(tmp_path):
    result = run_cli('reproduce', '--figure', '12', '--out', str(tmp_path))
    assert result.returncode == 0, result.stderr
    assert (tmp_path / 'fig12.png').stat().st_size > 20_000
    events = {r['event']: float(r['t_s']) for r in read_csv(tmp_path / 'fig12_events.csv')}
    assert events['A'] < events['C'] < events['D'] and events['B'] < events['C']
    assert abs(events['min_edge_acceleration_g'] - 38.6) < 0.05
    rows = read_csv(tmp_path / 'fig12.csv')
    general = [float(r['general_m_s2']) for r in rows]
    assert max(general) > 3.0 and min(general) < -5.0  # de-stress up, impact down


def test_sweep_on_a_local_dask_cluster_matches_the_serial_run(tmp_path):
    distributed = pytest.importorskip('distributed')
    widths, masses, speeds = [1.5e-3, 3e-3], [14.37, 40.0], [20.0]
    serial = figures.sweep(widths, masses, speeds, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None, host='127.0.0.1') as cluster:
        remote = figures.sweep(widths, masses, speeds, scheduler=cluster.scheduler_address,
                               progress=False)
    assert len(serial) == len(remote) == 4
    for a, b in zip(serial, remote):
        for key in a:
            same = a[key] == b[key] or (isinstance(a[key], float) and math.isnan(a[key])
                                        and math.isnan(b[key]))
            assert same, (key, a[key], b[key])
    # and the grid follows the physics: heavier rings fly shorter (Fig. 14a)
    by = {(r['width'], r['inner_mass']): r['tti_ad'] for r in serial}
    assert by[(3e-3, 40.0)] < by[(3e-3, 14.37)]


def test_sweep_command_and_local_workers(tmp_path):
    out = tmp_path / 'sweep.csv'
    result = run_cli('sweep', '--widths', '0.002,0.003', '--speeds', '20,40', '--out', str(out),
                     '--workers', '2', '--quiet')
    assert result.returncode == 0, result.stderr
    rows = read_csv(out)
    assert len(rows) == 4
    single = measure_first_passage(0.003, shaft_hz=40.0)
    row = next(r for r in rows if float(r['width']) == 0.003 and float(r['shaft_hz']) == 40.0)
    assert float(row['tti_ad']) == single.tti_ad
    bad = run_cli('sweep', '--widths', 'wide', '--out', str(out))
    assert bad.returncode == 2 and 'comma-separated' in bad.stderr
    unreachable = run_cli('sweep', '--widths', '0.002', '--out', str(out), '--scheduler',
                          'tcp://127.0.0.1:1', '--quiet')
    assert unreachable.returncode == 2 and 'cannot reach the Dask scheduler' in \
        unreachable.stderr


def test_report_of_a_bag(tmp_path):
    bag = simulate_bag(tmp_path / 'bag', 0.002, 1.0)
    out = tmp_path / 'report.png'
    result = run_cli('report', '--bag', str(bag), '--out', str(out))
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 30_000 and 'width 2.0' in result.stdout
