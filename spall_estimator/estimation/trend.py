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
Spall growth: a robust growth rate with its interval, and the time left to a width.

:func:`growth_trend` fits the Theil-Sen line (the median of the pairwise slopes,
``scipy.stats.theilslopes``) through widths over stream time. Its 95% interval assumes
independent points, which neither consecutive windowed estimates (their windows
overlap) nor thousands of passages (the pairs grow as n²) are: the points are first
gathered into time bins at least ``min_spacing`` apart (a window's span), at most
``max_points`` of them, each bin's median width at its median time. The time to the
error width is counted from the last point along the fitted line, and only while the
spall grows (the interval's lower end above zero).

The interval also carries the estimator's calibration: a width read a fraction ``u``
off reads its growth ``u`` off too (BENCHMARKS.md: mean width error 0.97% over the
accuracy grid), so the half-widths are widened to ``sqrt(stat² + (u·rate)²)`` with
``u = CALIBRATION`` (1%). Without it a clean stream's sampling interval is a tenth of a
per cent wide and misses the true rate by the estimator's few tenths of a per cent of
width-dependent bias.

The same calibration bounds what counts as growth: the estimate itself may shift by
that share of the width without the spall growing (a mount that warms and the
equaliser's refit moved a steady 2 mm spall's estimate by 20 um over 20 s: 0.8 mm/h,
its interval above zero), so the spall grows only where the interval's lower end rises
more than ``u`` times the width over the points' span (``Trend.floor``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math

import numpy as np
import numpy.typing as npt

#: relative calibration uncertainty of the widths, and so of their growth rate [1]
CALIBRATION = 0.01


@dataclass(frozen=True)
class Trend:
    """
    A spall's growth.

    :param rate: growth rate [m/s]; NaN with too few points.
    :param ci: its 95% interval ``(low, high)`` [m/s].
    :param time_to_error: stream time from the last point until the fitted width reaches
        the error width [s]; 0 when already past it; ``None`` when the spall is not
        (significantly) growing or the rate is unknown.
    :param width_now: the fitted width at the last point [m].
    :param n_points: bins the fit rests on [1].
    :param span: stream time the points span [s].
    :param intercept: fitted width at stream time 0 [m].
    :param floor: least growth rate told from a shift of the estimate itself: the
        calibration's share of the width over the span [m/s].
    """

    rate: float
    ci: tuple[float, float]
    time_to_error: float | None
    width_now: float
    n_points: int
    span: float
    intercept: float = math.nan
    floor: float = 0.0

    @property
    def growing(self) -> bool:
        """Whether the interval lies above zero and above :attr:`floor` [bool]."""
        return math.isfinite(self.ci[0]) and self.ci[0] > max(self.floor, 0.0)


def bin_medians(t: npt.ArrayLike, w: npt.ArrayLike, min_spacing: float = 0.0,
                max_points: int = 400) -> tuple[npt.NDArray[np.float64],
                                                npt.NDArray[np.float64]]:
    """
    Gather points into equal time bins and take each bin's medians.

    :param t: stream times [s].
    :param w: widths [m].
    :param min_spacing: least bin length [s] (a window's span, so bins are independent).
    :param max_points: most bins [1].
    :returns: ``(times, widths)`` of the non-empty bins, in time order.
    """
    t = np.asarray(t, dtype=float)
    w = np.asarray(w, dtype=float)
    if t.shape != w.shape:
        raise ValueError(f't and w must have the same shape, got {t.shape} and {w.shape}')
    ok = np.isfinite(t) & np.isfinite(w)
    t, w = t[ok], w[ok]
    if t.size == 0:
        return t, w
    order = np.argsort(t, kind='stable')
    t, w = t[order], w[order]
    span = float(t[-1] - t[0])
    n = max_points
    if min_spacing > 0.0:
        n = min(n, max(1, int(span // min_spacing)))
    n = max(1, min(n, t.size))
    if n == t.size:
        return t, w
    edges = np.linspace(t[0], t[-1], n + 1)
    index = np.clip(np.searchsorted(edges, t, side='right') - 1, 0, n - 1)
    bt, bw = [], []
    for k in range(n):
        sel = index == k
        if sel.any():
            bt.append(float(np.median(t[sel])))
            bw.append(float(np.median(w[sel])))
    return np.array(bt), np.array(bw)


def growth_trend(t: npt.ArrayLike, w: npt.ArrayLike, error_width: float,
                 min_spacing: float = 0.0, max_points: int = 400, level: float = 0.95,
                 min_points: int = 5, calibration: float = CALIBRATION) -> Trend:
    """
    Fit the growth of a spall's width over stream time.

    :param t: stream times [s].
    :param w: widths [m] (non-finite ones are left out).
    :param error_width: the width whose time of arrival is wanted [m].
    :param min_spacing: least time between two independent points [s] (a window's span).
    :param max_points: most points the fit uses, after binning [1].
    :param level: confidence level of the interval, in (0, 1).
    :param min_points: fewest bins for a fit [1].
    :param calibration: relative calibration uncertainty of the widths [1] (0: the
        sampling interval alone).
    :returns: the trend (NaN rate with fewer than ``min_points`` bins or no time span).
    """
    if not 0.0 < level < 1.0:
        raise ValueError(f'level must lie in (0, 1), got {level!r}')
    bt, bw = bin_medians(t, w, min_spacing, max_points)
    span = float(bt[-1] - bt[0]) if bt.size else 0.0
    if bt.size < min_points or not span > 0.0:
        now = float(bw[-1]) if bw.size else math.nan
        return Trend(math.nan, (math.nan, math.nan), None, now, int(bt.size), span)
    from scipy.stats import theilslopes
    fit = theilslopes(bw, bt, alpha=level)
    rate, intercept = float(fit.slope), float(fit.intercept)
    cal = calibration * abs(rate)
    lo = rate - math.hypot(rate - float(fit.low_slope), cal)
    hi = rate + math.hypot(float(fit.high_slope) - rate, cal)
    now = intercept + rate * float(bt[-1])
    trend = Trend(rate, (lo, hi), None, now, int(bt.size), span, intercept,
                  calibration * abs(now) / span)
    if trend.growing and math.isfinite(error_width):
        return replace(trend, time_to_error=max(0.0, (error_width - now) / rate))
    return trend
