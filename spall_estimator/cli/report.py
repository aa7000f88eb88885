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
Draw a report of a bag or a recording: passages, times-to-impact, the estimate over time.

Runs the estimator over the bag or recording (as ``estimate`` does) and draws, into one PNG: a few
passages with the detected A and D marked on the acceleration, the histogram of the
per-passage A-to-D times, and the width estimate with its 95% interval over time.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from spall_estimator.cli.common import add_config_argument, add_input_arguments
from spall_estimator.cli.common import open_stream, operating_point, save_figure
from spall_estimator.errors import BagError
from spall_estimator.estimation.estimator import DEFAULT_METHOD, ESTIMATOR_METHODS
from spall_estimator.estimation.estimator import SpallEstimator
from spall_estimator.transport import bags

KEEP_SECONDS = 2.0  # of signal kept for the passage panel


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    add_input_arguments(parser)
    parser.add_argument('--out', required=True, metavar='FILE.png')
    add_config_argument(parser)
    parser.add_argument('--topic', default=bags.ACCEL_TOPIC)
    parser.add_argument('--method', choices=ESTIMATOR_METHODS, default=DEFAULT_METHOD)


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    config, default_hz, load = operating_point(args)
    reader, label = open_stream(args, args.topic)
    speed = args.shaft_hz
    est = None
    kept, kept_t0 = [], None
    history = []  # (t, width, lo, hi)
    early = []    # passages found in the kept first seconds
    for item in reader.items():
        if isinstance(item, bags.SpeedSample):
            speed = speed if args.shaft_hz is not None else item.shaft_hz
            continue
        if isinstance(item, bags.BadFrame):
            continue
        if est is None:
            est = SpallEstimator(config.bearing, item.sample_rate, load, method=args.method)
            fs = item.sample_rate
            kept_t0 = item.t0
        if item.t0 - kept_t0 < KEEP_SECONDS:
            kept.append(item.samples.copy())
        found = est.process(item.samples, item.t0, speed if speed is not None else default_hz)
        if item.t0 - kept_t0 < KEEP_SECONDS:
            early.extend(found)
        if found:
            e = est.estimate()
            if math.isfinite(e.width):
                history.append((item.t0, e.width, e.ci[0], e.ci[1]))
    if est is None:
        raise BagError(f'{label} holds no valid frame on {args.topic}')
    x = np.concatenate(kept)
    t = kept_t0 + np.arange(len(x)) / fs
    passes = est.passes
    all_tti = [p.tti_ad for p in passes]
    e = est.estimate()
    fig = plt.figure(figsize=(12, 8))
    grid = fig.add_gridspec(2, 3)
    # passages of the kept first seconds (the window holds the latest ones)
    shown = [p for p in early if p.t_a > kept_t0 and p.t_d < t[-1]][:3]
    for k, p in enumerate(shown):
        ax = fig.add_subplot(grid[0, k])
        sel = (t > p.t_a - 0.5e-3) & (t < p.t_d + 0.8e-3)
        ax.plot((t[sel] - p.t_a) * 1e3, x[sel], '.-', ms=3, lw=0.8)
        for name, tm, colour in (('A', p.t_a, 'tab:green'), ('D', p.t_d, 'tab:red')):
            ax.axvline((tm - p.t_a) * 1e3, color=colour, lw=1)
            ax.text((tm - p.t_a) * 1e3, ax.get_ylim()[1], f' {name}', va='top', color=colour)
        ax.set_title(f'passage at {p.t_a - kept_t0:.4f} s: A-D {p.tti_ad * 1e3:.3f} ms',
                     fontsize=9)
        ax.set_xlabel('time from A [ms]')
        ax.set_ylabel('acceleration [m/s²]')
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(grid[1, 0])
    if all_tti:
        ax.hist(np.array(all_tti) * 1e3, bins=40, color='tab:blue')
    ax.set_xlabel('A-to-D time per passage [ms]')
    ax.set_ylabel('passages')
    ax.set_title(f'{len(all_tti)} passages in the window, {e.n_rejected} rejected', fontsize=9)
    ax = fig.add_subplot(grid[1, 1:])
    if history:
        h = np.array(history)
        ax.fill_between(h[:, 0] - kept_t0, h[:, 2] * 1e3, h[:, 3] * 1e3, alpha=0.3,
                        label='95% interval')
        ax.plot(h[:, 0] - kept_t0, h[:, 1] * 1e3, label=f'estimate ({args.method})')
    from spall_estimator.estimation.trend import growth_trend
    from spall_estimator.parameters import ESTIMATOR_DEFAULTS
    error_width = ESTIMATOR_DEFAULTS['health.error_width']
    # over the windowed estimates, binned a window's span apart (as the node does)
    span = passes[-1].t_d - passes[0].t_d if len(passes) >= 2 else 0.0
    trend = growth_trend([h[0] for h in history], [h[1] for h in history], error_width,
                         min_spacing=span)
    if math.isfinite(trend.rate):
        xs = np.array([history[0][0], history[-1][0]])
        ax.plot(xs - kept_t0, (trend.intercept + trend.rate * xs) * 1e3, color='tab:green',
                lw=1, label=f'growth {trend.rate * 3.6e6:.3g} mm/h '
                f'[{trend.ci[0] * 3.6e6:.3g}, {trend.ci[1] * 3.6e6:.3g}]')
    truth = (reader.truth or {}).get('width_m')
    if truth and not (reader.truth or {}).get('growth_rate_m_s'):
        ax.axhline(truth * 1e3, color='k', ls='--', lw=1, label='simulated width')
    ax.set_xlabel('stream time [s]')
    ax.set_ylabel('spall width [mm]')
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    width_text = f'{e.width * 1e3:.3f} mm' if math.isfinite(e.width) else 'none'
    ax.set_title(f'width estimate: {width_text}; flags: {", ".join(e.flags) or "none"}',
                 fontsize=9)
    fig.suptitle(f'{Path(args.bag or args.input).name}: outer-race spall report')
    fig.tight_layout()
    save_figure(fig, args.out)
    print(f'wrote {args.out}: {e.n_passes} passages, width {width_text}')
    return 0
