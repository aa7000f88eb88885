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

"""
Figures 12, 13 and 14 of the paper from this project's own models, as data and PNGs.

Each ``figure_*`` function returns its data as rows (written as CSV) and draws a PNG
with matplotlib's headless Agg backend. The general-model passages are independent
tasks, run serially, over the local cores or on a Dask cluster.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from spall_estimator.physics import closed_form as cf
from spall_estimator.physics.bearing import Bearing
from spall_estimator.physics.general_model import GeneralModel
from spall_estimator.physics.reduced_model import passage as reduced_passage
from spall_estimator.reproduction.parallel import run_tasks
from spall_estimator.reproduction.passage import measure_first_passage, PassageTiming

EXPRESSIONS = ('polar', 'polar-exact', 'cartesian', 'reference')
LABELS = {'polar': 'Polar, Eq. 21-25', 'polar-exact': 'Polar, exact edges (this project)',
          'cartesian': 'Cartesian, Eq. 10', 'reference': 'Reference, Eq. 12',
          'general': 'General model (A to D)', 'reduced': 'Reduced model'}


def _plt():
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    return plt


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """
    Write rows of plain values.

    :param path: CSV file.
    :param rows: dicts with the same keys.
    """
    with open(path, 'w', newline='') as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _task(args: tuple[float, float, float]) -> PassageTiming:
    width, mass, hz = args
    return measure_first_passage(width, inner_mass=mass, shaft_hz=hz)


def sweep(widths: Sequence[float], masses: Sequence[float], speeds: Sequence[float],
          workers: int = 1, scheduler: str | None = None, progress: bool = True
          ) -> list[dict[str, Any]]:
    """
    General-model passages over a grid, with every closed form beside each.

    :param widths: spall widths [m].
    :param masses: inner ring masses [kg] (radial load ``m g``).
    :param speeds: shaft speeds [Hz].
    :param workers: local processes.
    :param scheduler: Dask scheduler address, or None.
    :param progress: draw a progress bar.
    :returns: one row per grid point: the timing and each expression's B-to-C time.
    """
    tasks = [(float(w), float(m), float(s)) for w in widths for m in masses for s in speeds]
    results = run_tasks(_task, tasks, workers=workers, scheduler=scheduler,
                        label='general-model passages', show_progress=progress)
    rows = []
    for r in results:
        row = r.as_dict()
        bearing = Bearing(inner_mass=r.inner_mass)
        for expr in EXPRESSIONS:
            try:
                t = float(cf.tti_from_width(bearing, r.width, r.shaft_hz, r.radial_load, expr))
            except ValueError:
                t = math.nan
            row[f'tti_{expr}'] = t
        rows.append(row)
    return rows


# ------------------------------------------------------------------------ Fig. 12
def figure_12(out: Path, width: float = 2e-3) -> list[dict[str, Any]]:
    """
    One passage's outer ring acceleration, general and reduced models, A B C D marked.

    :param out: output folder.
    :param width: spall width [m].
    :returns: the CSV rows.
    """
    bearing = Bearing()
    hz, load = 20.0, bearing.inner_ring_weight
    cell = 1.0 / 204800.0
    model = GeneralModel(bearing, hz, load, width, cell_dt=cell, n_sub=8)
    period = 1.0 / bearing.ball_pass_frequency_outer(hz)
    acc = model.run(int(1.3 * period / cell))
    events = [e for e in model.drain_events() if e.ball == 0]
    kinds = [e.kind for e in events]
    t_entry = events[kinds.index('entry')].time
    t_b = events[kinds.index('disconnect')].time
    t_c = events[kinds.index('impact')].time
    t = (np.arange(len(acc)) + 0.5) * cell
    sel = (t > t_entry - 0.2e-3) & (t < t_c + 1.5e-3)
    i_a = np.flatnonzero((t > t_entry) & (t < t_c))[np.argmax(acc[(t > t_entry) & (t < t_c)])]
    after = np.flatnonzero(t > t_c)
    dips = after[1:-1][(acc[after][1:-1] < acc[after][:-2]) & (acc[after][1:-1] <= acc[after][2:])]
    i_d = int(dips[0]) if dips.size else int(after[np.argmin(acc[after])])
    red = reduced_passage(bearing, hz, load, width, duration=t_c - t_entry + 1.6e-3, dt=0.25e-6)
    w_shaft = 2 * math.pi * hz
    phi_g = (t[sel] - t_entry) * w_shaft
    t_red = np.arange(len(red.acceleration)) * red.dt
    red_on_grid = np.interp(t[sel] - t_entry, t_red, red.acceleration, left=0.0, right=np.nan)
    marks = {'A': t[i_a], 'B': t_b, 'C': t_c, 'D': t[i_d]}
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for ax, zoom in zip(axes, (False, True)):
        ax.plot(phi_g / math.pi, acc[sel], lw=1.0, label=LABELS['general'].split(' (')[0])
        ax.plot(phi_g / math.pi, red_on_grid, lw=1.0, ls='--', label=LABELS['reduced'])
        for name, tm in marks.items():
            ph = (tm - t_entry) * w_shaft / math.pi
            ax.axvline(ph, color='grey', lw=0.6)
            ax.text(ph, ax.get_ylim()[1] if not zoom else 0.0, f' {name}', va='top')
        ax.set_xlabel('shaft angle from the ball reaching the leading edge, φ [π rad]')
        ax.set_ylabel('vertical outer ring acceleration [m/s²]')
        ax.grid(alpha=0.3)
        if zoom:
            ax.set_xlim(-0.0005, 0.006)
            ax.set_ylim(-2.0, 1.3 * float(np.nanmax(acc[sel])))
            ax.set_title('b  beginning of the interaction')
        else:
            ax.set_title(f'a  whole interaction, {width * 1e3:g} mm spall, Table 1, 20 rps')
            ax.legend(loc='lower left')
    fig.tight_layout()
    fig.savefig(out / 'fig12.png', dpi=110)
    plt.close(fig)
    rows = [{'phi_rad': float(p), 't_s': float(tt - t_entry), 'general_m_s2': float(g),
             'reduced_m_s2': float(r)}
            for p, tt, g, r in zip(phi_g, t[sel], acc[sel], red_on_grid)]
    # the events as the first rows' companions: one row each, in a second file
    write_csv(out / 'fig12_events.csv',
              [{'event': k, 't_s': v - t_entry, 'phi_rad': (v - t_entry) * w_shaft}
               for k, v in marks.items()]
              + [{'event': 'A_reduced', 't_s': float(t_red[np.argmax(red.acceleration[
                  :int(red.t_impact / red.dt)])]), 'phi_rad': math.nan},
                 {'event': 'min_edge_acceleration_g',
                  't_s': cf.min_edge_acceleration(bearing, hz) / 9.81, 'phi_rad': math.nan}])
    return rows


# ------------------------------------------------------------------------ Fig. 13
def figure_13(out: Path, workers: int = 1, scheduler: str | None = None,
              widths: Sequence[float] | None = None) -> list[dict[str, Any]]:
    """
    Spall width against A-to-D shaft angle: general model and the closed forms.

    :param out: output folder.
    :param workers: local processes.
    :param scheduler: Dask scheduler, or None.
    :param widths: widths [m] (0.5 to 4.5 mm by default).
    :returns: the CSV rows.
    """
    widths = list(widths) if widths is not None else list(np.arange(0.5, 4.51, 0.25) * 1e-3)
    rows = sweep(widths, [14.37], [20.0], workers, scheduler)
    bearing = Bearing()
    hz, load = 20.0, bearing.inner_ring_weight
    for row in rows:
        # the paper's Fig. 13b: the width each expression reads from the general model's
        # A-to-D time, against the true width
        for expr in EXPRESSIONS:
            try:
                w = float(cf.width_from_tti(bearing, row['tti_ad'], hz, load, expr))
            except ValueError:
                w = math.nan
            row[f'width_{expr}'] = w
            row[f'error_{expr}_pct'] = 100.0 * (w / row['width'] - 1.0)
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    good = [r for r in rows if r['disconnects'] and math.isfinite(r['tti_ad'])]
    w_mm = np.array([r['width'] for r in good]) * 1e3
    ax1.plot([r['angle_ad'] / math.pi for r in good], w_mm, 'ko', label=LABELS['general'])
    fine = np.linspace(0.35e-3, 4.6e-3, 120)
    for expr, style in zip(EXPRESSIONS, ('-', '-.', '--', ':')):
        t = np.array([float(cf.tti_from_width(bearing, w, hz, load, expr)) for w in fine])
        ax1.plot(cf.tti_to_shaft_angle(t, hz) / math.pi, fine * 1e3, style, label=LABELS[expr])
        ax2.plot(w_mm, [r[f'error_{expr}_pct'] for r in good], style + 'o', ms=3,
                 label=LABELS[expr])
    ax1.set_xlabel('angular distance Δφ [π rad]')
    ax1.set_ylabel('spall size [mm]')
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    ax1.set_title('a  spall size against the angular distance')
    ax2.axhline(0.0, color='k', lw=0.5)
    ax2.set_xlabel('spall size [mm]')
    ax2.set_ylabel('estimation error relative to the general model [%]')
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8)
    ax2.set_title("b  width read from the general model's A-to-D time")
    fig.tight_layout()
    fig.savefig(out / 'fig13.png', dpi=110)
    plt.close(fig)
    return rows


# ------------------------------------------------------------------------ Fig. 14
def figure_14(out: Path, workers: int = 1, scheduler: str | None = None,
              masses: Sequence[float] | None = None,
              speeds: Sequence[float] | None = None) -> list[dict[str, Any]]:
    """
    A-to-D angle of a 2 mm spall against inner ring mass and against shaft speed.

    :param out: output folder.
    :param workers: local processes.
    :param scheduler: Dask scheduler, or None.
    :param masses: inner ring masses [kg] (20 to 110 by default).
    :param speeds: shaft speeds [Hz] (10 to 70 by default).
    :returns: the CSV rows (``sweep`` column: ``mass`` or ``speed``).
    """
    masses = list(masses) if masses is not None else list(np.arange(20.0, 111.0, 10.0))
    speeds = list(speeds) if speeds is not None else list(np.arange(10.0, 71.0, 10.0))
    by_mass = sweep([2e-3], masses, [20.0], workers, scheduler)
    by_speed = sweep([2e-3], [14.37], speeds, workers, scheduler)
    for r in by_mass:
        r['sweep'] = 'mass'
    for r in by_speed:
        r['sweep'] = 'speed'
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, rows, key, xlabel in ((ax1, by_mass, 'inner_mass', 'mass of the inner ring [kg]'),
                                  (ax2, by_speed, 'shaft_hz', 'shaft speed [rps]')):
        x = [r[key] for r in rows]
        ax.plot(x, [r['angle_ad'] / math.pi for r in rows], 'ko-', label=LABELS['general'])
        for expr, style in zip(('polar', 'polar-exact', 'cartesian'), ('-', '-.', '--')):
            ax.plot(x, [r[f'tti_{expr}'] * 2 * math.pi * r['shaft_hz'] / math.pi for r in rows],
                    style, label=LABELS[expr])
        ax.set_xlabel(xlabel)
        ax.set_ylabel('angular distance Δφ [π rad]')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    ax1.set_title('a  against the load (2 mm spall, 20 rps)')
    ax2.set_title('b  against the speed (2 mm spall, 14.37 kg)')
    fig.tight_layout()
    fig.savefig(out / 'fig14.png', dpi=110)
    plt.close(fig)
    return by_mass + by_speed
