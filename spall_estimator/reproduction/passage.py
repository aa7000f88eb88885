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
One ball passage measured on the general model: the unit of the figure sweeps.

The model's own event log gives the truth (entry, B, C); A and D are measured on
its output the way a sensor would see them (the de-stress maximum before the
impact, the first impact's extreme), timed to a fraction of a sample.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math

import numpy as np

from spall_estimator.physics.bearing import Bearing
from spall_estimator.physics.general_model import ModelEvent
from spall_estimator.simulation.simulator import BearingSimulator


@dataclass(frozen=True)
class PassageTiming:
    """
    Event times of the first passage [s] and its peaks [m/s^2] (NaN when absent).

    :param width: spall width [m].
    :param inner_mass: inner ring mass [kg].
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    """

    width: float
    inner_mass: float
    shaft_hz: float
    radial_load: float
    t_entry: float
    t_a: float
    t_b: float
    t_c: float
    t_d: float
    peak_a: float
    peak_d: float
    disconnects: bool

    @property
    def tti_ad(self) -> float:
        """Time from A to D [s]."""
        return self.t_d - self.t_a

    @property
    def angle_ad(self) -> float:
        """Shaft angle from A to D [rad]."""
        return self.tti_ad * 2.0 * math.pi * self.shaft_hz

    def as_dict(self) -> dict:
        """Plain values, for CSV rows."""
        out = asdict(self)
        out.update(tti_ad=self.tti_ad, angle_ad=self.angle_ad)
        return out


def _parabolic(x: np.ndarray, i: int) -> tuple[float, float]:
    y0, y1, y2 = x[i - 1], x[i], x[i + 1]
    den = y0 - 2 * y1 + y2
    d = 0.5 * (y0 - y2) / den if den else 0.0
    return i + d, y1 - 0.25 * (y0 - y2) * d


def measure_first_passage(width: float, inner_mass: float = 14.37, shaft_hz: float = 20.0,
                          radial_load: float | None = None, bearing: Bearing | None = None,
                          sample_rate: float = 51200.0, **sim_kwargs) -> PassageTiming:
    """
    Simulate until ball 0 has passed the spall and time its events.

    Same arguments as :func:`simulate_first_passage`, which also returns the signal and
    the model's events.

    :returns: the timing.
    """
    return simulate_first_passage(width, inner_mass, shaft_hz, radial_load, bearing,
                                  sample_rate, **sim_kwargs)[0]


def simulate_first_passage(width: float, inner_mass: float = 14.37, shaft_hz: float = 20.0,
                           radial_load: float | None = None, bearing: Bearing | None = None,
                           sample_rate: float = 51200.0, **sim_kwargs
                           ) -> tuple[PassageTiming, np.ndarray, list[ModelEvent]]:
    """
    Simulate until ball 0 has passed the spall; time its events, keep signal and events.

    :param width: spall width [m].
    :param inner_mass: inner ring mass [kg] (replaces the bearing's).
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N]; ``inner_mass g`` by default.
    :param bearing: the bearing (Table 1 by default).
    :param sample_rate: output rate [Hz].
    :param sim_kwargs: passed to :class:`BearingSimulator` (``n_sub``, ``model``...).
    :returns: ``(timing, output samples [m/s^2], ball 0's events)``.
    """
    base = bearing or Bearing()
    b = Bearing(**{**asdict(base), 'inner_mass': inner_mass})
    load = radial_load if radial_load is not None else inner_mass * b.gravity
    sim = BearingSimulator(b, width, shaft_hz, load, sample_rate=sample_rate, **sim_kwargs)
    period = 1.0 / b.ball_pass_frequency_outer(shaft_hz)
    x = sim.read(int(1.6 * period * sample_rate))
    events = [e for e in sim.drain_events() if e.ball == 0]
    kinds = [e.kind for e in events]
    nan = math.nan
    t_entry = events[kinds.index('entry')].time if 'entry' in kinds else nan
    if 'impact' not in kinds:
        return PassageTiming(width, inner_mass, shaft_hz, load, t_entry, nan, nan, nan, nan,
                             nan, nan, False), x, events
    t_c = events[kinds.index('impact')].time
    disconnects = 'disconnect' in kinds and kinds.index('disconnect') < kinds.index('impact')
    t_b = events[kinds.index('disconnect')].time if disconnects else nan
    t = np.arange(len(x)) / sample_rate
    win_a = np.flatnonzero((t > t_entry) & (t < t_c))
    win_d = np.flatnonzero((t > t_c) & (t < t_c + 60e-6))
    if win_a.size < 3 or win_d.size < 1:
        return PassageTiming(width, inner_mass, shaft_hz, load, t_entry, nan, t_b, t_c, nan,
                             nan, nan, disconnects), x, events
    (pa, ya) = _parabolic(x, int(win_a[np.argmax(x[win_a])]))
    (pd, yd) = _parabolic(x, int(win_d[np.argmin(x[win_d])]))
    timing = PassageTiming(width, inner_mass, shaft_hz, load, t_entry, pa / sample_rate, t_b,
                           t_c, pd / sample_rate, float(ya), float(yd), disconnects)
    return timing, x, events
