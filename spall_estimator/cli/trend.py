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
Plot a bearing's estimate history with its growth trend and the projected error width.

Reads the SQLite history an estimator node keeps (parameter history.path), fits the
growth rate as the node does (Theil-Sen over time bins a window's span apart, 95%
interval), and draws the width with its interval over stream time, the fitted line,
the error width and where the line crosses it. --csv writes one row per stored
estimate (stamp_s, width_m, ci_low_m, ci_high_m, tti_s, n_passes, flags, shaft_hz,
load_n, method, hardware_id, basis, window_s).
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import astuple, fields
import math

from spall_estimator.cli.common import positive_float, save_figure
from spall_estimator.errors import SpallEstimatorError
from spall_estimator.parameters import ESTIMATOR_DEFAULTS


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    parser.add_argument('--history', required=True, metavar='FILE',
                        help='the history file (history.path of the estimator node)')
    parser.add_argument('--out', metavar='FILE.png', help='write the plot here')
    parser.add_argument('--csv', metavar='FILE.csv', help='write the stored estimates here')
    parser.add_argument('--error-width', type=positive_float,
                        default=ESTIMATOR_DEFAULTS['health.error_width'], metavar='M',
                        help='width the projection runs to [m] (default '
                        f"{ESTIMATOR_DEFAULTS['health.error_width']:g})")
    parser.add_argument('--seconds', type=positive_float, metavar='S',
                        help='fit over this much stream time back from the newest estimate '
                        '[s] (default: all of it)')


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    import numpy as np
    from spall_estimator.estimation.trend import growth_trend
    from spall_estimator.transport.history import HistoryRow, read_history

    if not args.out and not args.csv:
        raise SpallEstimatorError('nothing to do: give --out FILE.png, --csv FILE.csv or both')
    rows = read_history(args.history)
    if not rows:
        raise SpallEstimatorError(f'{args.history} holds no estimate yet')
    t = np.array([r.stamp_s for r in rows])
    w = np.array([r.width_m for r in rows])
    sel = t >= (t[-1] - args.seconds if args.seconds else -math.inf)
    spans = [r.window_s for r in rows if r.window_s > 0]
    trend = growth_trend(t[sel], w[sel], args.error_width,
                         min_spacing=float(np.median(spans)) if spans else 0.0)
    if args.csv:
        try:
            with open(args.csv, 'w', newline='', encoding='utf-8') as f:
                out = csv.writer(f)
                out.writerow([fl.name for fl in fields(HistoryRow)])
                out.writerows(astuple(r) for r in rows)
        except OSError as err:
            raise SpallEstimatorError(f'cannot write {args.csv}: {err.strerror}') from err
    if args.out:
        _plot(args, rows, trend)
    rate = (f'{trend.rate * 3.6e6:.4g} mm/h (95% interval {trend.ci[0] * 3.6e6:.4g} to '
            f'{trend.ci[1] * 3.6e6:.4g} mm/h)' if math.isfinite(trend.rate) else 'unknown')
    left = ('not growing' if trend.time_to_error is None else
            f'{args.error_width * 1e3:g} mm in {trend.time_to_error / 3600:.4g} h')
    print(f'{args.history}: {len(rows)} estimates over {t[-1] - t[0]:.1f} s of stream; '
          f'growth {rate}; {left}'
          + (f'; wrote {args.out}' if args.out else '') + (f', {args.csv}' if args.csv else ''))
    return 0


def _plot(args: argparse.Namespace, rows, trend) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np

    t = np.array([r.stamp_s for r in rows])
    t0 = t[0]
    x = t - t0
    w = np.array([r.width_m for r in rows]) * 1e3
    lo = np.array([r.ci_low_m for r in rows]) * 1e3
    hi = np.array([r.ci_high_m for r in rows]) * 1e3
    fig, ax = plt.subplots(figsize=(10, 5))
    ax.fill_between(x, lo, hi, alpha=0.25, color='tab:blue', label='95% interval')
    ax.plot(x, w, '.', ms=2, color='tab:blue', label='windowed estimate')
    ax.axhline(args.error_width * 1e3, color='tab:red', ls='--', lw=1,
               label=f'error width {args.error_width * 1e3:g} mm')
    if math.isfinite(trend.rate):
        end = x[-1]
        if trend.time_to_error is not None:
            end = max(end, x[-1] + trend.time_to_error)
        xs = np.array([x[0], end])
        ys = (trend.intercept + trend.rate * (xs + t0)) * 1e3
        ax.plot(xs, ys, color='k', lw=1.2,
                label=f'trend {trend.rate * 3.6e6:.3g} mm/h '
                f'[{trend.ci[0] * 3.6e6:.3g}, {trend.ci[1] * 3.6e6:.3g}]')
        if trend.time_to_error is not None:
            cross = x[-1] + trend.time_to_error
            ax.plot([cross], [args.error_width * 1e3], 'o', color='tab:red')
            ax.annotate(f'reached in {trend.time_to_error / 3600:.3g} h', (cross,
                        args.error_width * 1e3), textcoords='offset points', xytext=(-10, 8),
                        ha='right', fontsize=9)
    ax.set_xlabel(f'stream time from {t0:.3f} s [s]')
    ax.set_ylabel('spall width [mm]')
    ax.set_title(f'{rows[-1].hardware_id}: spall width history ({len(rows)} estimates)')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc='upper left')
    fig.tight_layout()
    save_figure(fig, args.out)
