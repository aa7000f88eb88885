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

"""Spall growth: the Theil-Sen trend, the SQLite history, and a simulated growing spall."""

import csv
import json
import math
import sqlite3
import subprocess

from conftest import executable
import numpy as np
from numpy.testing import assert_allclose
import pytest
from spall_estimator.estimation.trend import bin_medians, growth_trend
from spall_estimator.transport.history import APPLICATION_ID, History, HistoryRow
from spall_estimator.transport.history import read_history


def test_a_noisy_line_gives_its_slope_and_an_interval_holding_it():
    # 50 noise draws: the 95% interval (sampling alone) holds the true slope about 95% of
    # the time, and the slope is unbiased
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 100.0, 2000)
    held, slopes = 0, []
    for _ in range(50):
        w = 1e-3 + 2e-6 * t + rng.normal(0.0, 2e-5, t.size)
        tr = growth_trend(t, w, 3e-3, calibration=0.0)
        slopes.append(tr.rate)
        held += tr.ci[0] <= 2e-6 <= tr.ci[1]
    assert 44 <= held <= 50
    assert_allclose(np.mean(slopes), 2e-6, rtol=0.01)


def test_time_to_error_and_not_growing():
    t = np.arange(0.0, 60.0, 0.5)
    tr = growth_trend(t, 1e-3 + 1e-5 * t, 3e-3)
    # the line reaches 3 mm at t = 200 s: 200 - 59.5 s after the last point
    assert_allclose(tr.rate, 1e-5, rtol=1e-9)
    assert_allclose(tr.time_to_error, 200.0 - 59.5, rtol=1e-6)
    assert tr.growing and tr.ci[0] < 1e-5 < tr.ci[1]   # the 1% calibration widens it
    flat = growth_trend(t, 2e-3 + 1e-5 * np.sin(t), 3e-3)
    assert not flat.growing and flat.time_to_error is None
    past = growth_trend(t, 4e-3 + 1e-6 * t, 3e-3)
    assert past.time_to_error == 0.0
    # an estimate that moves by less than the 1% calibration of the width (a chain the
    # equaliser refits) is no growth, however tight its interval: 2 mm rising 15 um
    # (0.75%) within 20 s; the same rate kept up for 60 s (2.2%) is
    short = growth_trend(t[:40], 2e-3 + 7.5e-7 * t[:40], 3e-3)
    assert short.ci[0] > 0.0 and short.ci[0] < short.floor
    assert not short.growing and short.time_to_error is None
    assert_allclose(short.floor, 0.01 * short.width_now / 19.5, rtol=1e-9)
    kept = growth_trend(t, 2e-3 + 7.5e-7 * t, 3e-3)
    assert kept.growing and kept.time_to_error is not None
    assert math.isnan(growth_trend([0.0, 1.0], [1e-3, 2e-3], 3e-3).rate)


def test_bins_are_a_window_apart_and_medians():
    t = np.arange(0.0, 10.0, 0.01)
    w = np.where(np.arange(t.size) % 10 == 0, 1.0, 0.0)   # an outlier every 10th point
    bt, bw = bin_medians(t, w, min_spacing=1.0)
    assert bt.size == 9 and np.all(bw == 0.0)               # 9.99 s span, 1 s bins
    assert np.all(np.diff(bt) > 0.9)


def _row(t, w=2e-3):
    return HistoryRow(t, w, w * 0.99, w * 1.01, 6e-4, 100, '', 20.0, 140.97, 'polar-exact',
                      'bearing', 'passages', 1.4)


def test_history_survives_reopening_and_thins_old_rows(tmp_path):
    path = tmp_path / 'h.db'
    h = History(path, max_rows=100)
    for k in range(80):
        h.add(_row(float(k)))
    assert h.commit() == 80
    h.close()
    again = History(path, max_rows=100)
    assert again.set_aside is None and again.count() == 80
    assert again.last_stamp() == 79.0
    for k in range(80, 160):
        again.add(_row(float(k)))
    again.commit()
    rows = again.rows()
    # beyond 100 rows the older half lost every second row: the span stays whole
    assert again.count() <= 100 and again.thinned > 0
    assert rows[0].stamp_s == 0.0 and rows[-1].stamp_s == 159.0
    gaps = np.diff([r.stamp_s for r in rows])
    assert gaps[:10].min() >= 2.0 and gaps[-10:].max() == 1.0
    again.close()
    assert read_history(path)[-1] == _row(159.0)


@pytest.mark.parametrize('content, kind', [
    (b'not a database at all' * 10, 'foreign'),
    (None, 'foreign'),             # another program's SQLite file
    ('damaged', 'damaged'),        # this project's file with its pages trampled
])
def test_a_bad_file_is_set_aside_not_deleted(tmp_path, content, kind):
    path = tmp_path / 'h.db'
    if content is None:
        db = sqlite3.connect(path)
        db.execute('CREATE TABLE other (x)')
        db.commit()
        db.close()
    elif content == 'damaged':
        h = History(path)
        for k in range(2000):
            h.add(_row(float(k)))
        h.close()
        blob = bytearray(path.read_bytes())
        blob[4096:len(blob) - 10] = b'\xff' * (len(blob) - 4106)
        path.write_bytes(bytes(blob))
    else:
        path.write_bytes(content)
    original = path.read_bytes()
    h = History(path)
    assert h.set_aside is not None and f'.{kind}-' in h.set_aside
    assert len(h.set_aside.splitlines()) == 1
    kept = [p for p in tmp_path.iterdir() if p.name.startswith(f'h.db.{kind}-')
            and not p.name.endswith(('-wal', '-shm'))]
    assert len(kept) == 1 and kept[0].read_bytes() == original
    assert h.count() == 0
    h.add(_row(1.0))
    h.close()
    db = sqlite3.connect(path)
    assert db.execute('PRAGMA application_id').fetchone()[0] == APPLICATION_ID
    db.close()


def test_a_simulated_growing_spall_gives_its_rate(tmp_path):
    # 1.5 mm growing 50 um/s for 20 s: the bag's passages give the rate within 10% and an
    # interval that holds it; the trend command reads a history the same way
    bag = tmp_path / 'grow'
    sim = subprocess.run([str(executable('spall-estimator')), 'simulate', '--width', '0.0015',
                          '--growth-rate', '5e-5', '--duration', '20', '--out', str(bag),
                          '--start-stamp', '100', '--quiet'], capture_output=True, text=True,
                         timeout=600)
    assert sim.returncode == 0, sim.stderr
    out = subprocess.run([str(executable('spall-estimator')), 'estimate', '--bag', str(bag),
                          '--json'], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout)
    assert_allclose(r['growth_rate_m_s'], 5e-5, rtol=0.10)
    lo, hi = r['growth_rate_ci_m_s']
    assert lo <= 5e-5 <= hi
    # the width reaches 3 mm at 100 + 30 s of stream: the last passage is near 120 s
    last = max(p['t_d'] for p in r['passes'])
    assert_allclose(last + r['time_to_error_s'], 130.0, atol=1.0)
    # a history of these passages, read back by the trend command
    path = tmp_path / 'h.db'
    h = History(path)
    for p in r['passes']:
        h.add(_row(p['t_d'], p['width_m']))
    h.close()
    png, table = tmp_path / 'trend.png', tmp_path / 'trend.csv'
    res = subprocess.run([str(executable('spall-estimator')), 'trend', '--history', str(path),
                          '--out', str(png), '--csv', str(table)], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert png.stat().st_size > 10_000 and 'growth 1' in res.stdout
    with open(table) as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(r['passes']) and {'stamp_s', 'width_m'} <= set(rows[0])
    bad = subprocess.run([str(executable('spall-estimator')), 'trend', '--history',
                          str(png), '--out', str(tmp_path / 'x.png')], capture_output=True,
                         text=True, timeout=300)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1
