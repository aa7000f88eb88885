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
A phenomenological signal source with known A and D: the second source of the benchmarks.

No dynamics: every ball passage is a smooth de-stress pulse peaking at a chosen A, a
sharp impact (a 10 us half-sine of force, as the ring's acceleration) at D, a slower
re-loading and one weaker bounce, on the passage times of a ball-pass period with random
cage slip. It is drawn at four times the output rate, passed through any structural
modes there, decimated by the project's anti-aliasing decimator, and gets tones and
noise like the simulator's. What it checks is the signal processing: finding and timing
A and D through a measurement chain, independent of the general model's waveforms.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from spall_estimator.simulation.chain import Mode, ModeFilter
from spall_estimator.simulation.sensor import Decimator


def passage_signal(fs: float, seconds: float, period: float, tti_ad: float, *,
                   destress: float = 8.0, impact: float = 15.0, slip: float = 0.0,
                   modes: tuple[Mode, ...] = (), seed: int = 0,
                   first: float = 2e-3) -> tuple[npt.NDArray[np.float64], list[float]]:
    """
    Passages with A-to-D time ``tti_ad``, one every ball-pass ``period``.

    :param fs: output rate [Hz].
    :param seconds: duration [s].
    :param period: ball-pass period [s].
    :param tti_ad: A-to-D time of every passage [s].
    :param destress: de-stress peak [m/s^2].
    :param impact: impact depth (of the ring's acceleration before any chain) [m/s^2].
    :param slip: std of the random spacing of the passages, a fraction of the period [1].
    :param modes: structural modes the ring's signal passes through.
    :param seed: seed of the slip.
    :param first: time of the first A [s].
    :returns: ``(samples [m/s^2], times of A [s])``.
    """
    over = 4
    fc = fs * over
    n_out = int(round(seconds * fs))
    dec = Decimator(over)
    n_in = dec.needed(n_out)
    t = (np.arange(n_in) + 0.5) / fc   # cell centres [s]
    x = np.zeros(n_in)
    rng = np.random.default_rng([seed, 0xA])
    t_a = []
    ta = first
    tau = 0.35 * tti_ad + 30e-6            # de-stress pulse width [s]
    while ta < seconds + period:
        t_a.append(ta)
        ta += period * (1.0 + slip * float(rng.normal()))

    def template(tt: npt.NDArray[np.float64], t_imp: float) -> npt.NDArray[np.float64]:
        """One passage around its de-stress pulse's centre, the impact at ``t_imp``."""
        y = destress * np.exp(-0.5 * (tt / tau) ** 2)
        for at, depth in ((t_imp, impact), (t_imp + 0.4 * tti_ad + 150e-6, 0.6 * impact)):
            u = (tt - at) / 10e-6
            y -= depth * np.where((u > -0.5) & (u < 0.5), np.cos(math.pi * u), 0.0)
        # the re-loading: a broad dip after the impact
        return y - 0.3 * destress * np.exp(-0.5 * ((tt - t_imp - 0.3e-3) / 0.2e-3) ** 2)

    # A is the maximum of the whole passage, not the pulse's centre: find where the sum
    # peaks (it moves with the impact placed tti_ad after it) by a fixed-point iteration
    fine = np.linspace(-3.0 * tau, tti_ad, 20001)
    peak = 0.0
    for _ in range(8):
        peak = float(fine[int(np.argmax(template(fine, peak + tti_ad)))])
    for ta in t_a:
        lo = np.searchsorted(t, ta - 5 * tau)
        hi = np.searchsorted(t, ta + tti_ad + 2e-3)
        x[lo:hi] += template(t[lo:hi] - ta + peak, peak + tti_ad)
    for mode in modes:
        x = ModeFilter(fc, mode).process(x)
    out = dec.process(x, n_out)
    return out, [v for v in t_a if v < seconds]
