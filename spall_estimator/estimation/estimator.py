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
Spall width from measured A-to-D times: the timing model and the windowed estimate.

What a sensor measures is the time from A (the de-stress maximum) to D (the
impact's extreme); the paper's expressions give the time-to-impact from B
(disconnection) to C (start of the impact). Following Sect. 2.4 the two
differ by two short segments: A-B, where the outer ring's jerk vanishes just
before the ball leaves both raceways, and C-D, the rise of the impact force to
its peak (a part of the impact's contact time). Both are taken from the
reduced model of Sect. 2.3 (the outer ring driven by the closed-form ball
trajectory, Eq. 26-38) at the operating point, so the forward model of a
passage is ``t_AD(Δs) = t_BC(Δs; method) + (t_B - t_A) + (t_D - t_C)``, and the
width of a measured time is its inverse, tabulated at a grid of shaft speeds for the
load and interpolated between them (:func:`timing_model`).

The windowed estimate is the median of the last passages' widths with a 95%
distribution-free interval for the median (order statistics of the binomial).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace
from functools import lru_cache
import math
from statistics import NormalDist
from typing import Iterable, NamedTuple

import numpy as np
import numpy.typing as npt

from spall_estimator.detection import kernels
from spall_estimator.detection.detector import DetectorSettings, EventDetector, UNRESOLVED
from spall_estimator.detection.detector import flight_ring, impact_fraction_at, Rejection
from spall_estimator.detection.ensemble import BallPassLine, EnsembleSettings, EnsembleTiming
from spall_estimator.detection.ensemble import ImpactTracker
from spall_estimator.detection.ensemble import time_ensemble
from spall_estimator.detection.equaliser import BlindEqualiser, ChainMode, EqualiserSettings
from spall_estimator.detection.equaliser import fir_response, inverse_fir, StreamResampler
from spall_estimator.detection.equaliser import zero_phase_fir
from spall_estimator.errors import DomainError
from spall_estimator.physics import closed_form as cf
from spall_estimator.physics.bearing import Bearing
from spall_estimator.physics.reduced_model import passage as reduced_passage

#: methods the estimator offers; ``polar-exact`` is its default (see README)
ESTIMATOR_METHODS = cf.METHODS
DEFAULT_METHOD = 'polar-exact'

FLAG_BELOW_BOUND = 'below_lower_bound'
#: no flight is resolved (each spike after A is a re-loading corner, or no impact is seen
#: at all after the de-stresses): the width is at most the corner width,
#: CORNER_WIDTH_FACTOR times the lower bound, not the lower bound itself (a spall 13% over
#: it flies 14 us, and in noise its impact may not show). Also where the passages timed
#: the broad trough of the re-loading after an impact the chain did not pass
#: (RELOAD_SHARPNESS): at most the width the passages read
FLAG_UNRESOLVED = 'flight_unresolved'
FLAG_BEYOND_FLOOR = 'beyond_floor_limit'
FLAG_SPEED_MISSING = 'speed_missing'
FLAG_SPEED_RANGE = 'speed_out_of_range'
FLAG_LOAD_RANGE = 'load_out_of_range'
FLAG_FEW = 'few_passes'
FLAG_RATE_LOW = 'low_sample_rate'
FLAG_CHAIN = 'chain_not_equalised'
FLAG_LOW_DETECTION = 'low_detection_rate'
FLAG_NOISE = 'noise_unresolved'
#: the window's A-to-D times are not one population: a tenth of them are more than
#: SCATTER_RATIO times the median, or the median's 95% interval spans more than
#: SCATTER_INTERVAL of the width (D timed on different events: a chain's ring in the
#: flight taken for the impact, a bounce for some passages and the first impact for others,
#: noise)
FLAG_SCATTER = 'timing_scattered'
#: the single passages' median A-to-D time and the ensemble's (the tracked impacts aligned
#: and averaged, resolved, its impact sharp) differ by more than DISAGREE_SHARE of the
#: former, where the passages' impacts are near the noise (CROSS_SNR): one of the two timed
#: another event for D (behind a mount in noise, the passages the ring the de-stress
#: excites); the estimate is the ensemble's where it averages SWITCH_PASSAGES passages
FLAG_DISAGREE = 'ensemble_disagrees'
#: the width is the last resolved ensemble's, at most HOLD_SECONDS of stream old: the
#: newest ensemble (timed again every ENSEMBLE_EVERY passages) did not resolve its events
#: and the single passages are too few to trust. On a marginal stream the ensemble
#: resolves in some timings and not in others; without the hold the estimate flipped
#: between a width and ``noise_unresolved`` (or the few passages' width, flagged
#: ``low_detection_rate``: on Table 1 in noise they time a later, deeper impact, +19%)
FLAG_HELD = 'ensemble_held'

#: what an estimate rests on: the median of single passages, or the ensemble of aligned
#: passages (where single passages drown in noise)
BASIS_PASSAGES = 'passages'
BASIS_ENSEMBLE = 'ensemble'

#: a ball-pass line this far above its neighbourhood in the squared envelope's spectrum
#: says impacts repeat at the ball-pass period: noise alone gives 4-10 dB over 10 s,
#: impacts at an impact-to-noise ratio of 1 give 16-27 dB (BENCHMARKS.md) [dB]
LINE_DB = 13.0

#: a ball-pass line is evidence of a hidden spall only if its amplitude (the square root
#: of the squared envelope's ball-pass component, BallPassLine.line_amplitude) is at least
#: this share of F_c / m_o (the central ball's load over the outer ring's mass: the ring's
#: acceleration when that load leaves it, Sect. 2.4): spalls of 0.75-2 mm under noise at
#: impact-to-noise ratios 1-2 give 6.8-18%, a healthy bearing's varying compliance
#: 0.03-0.15% whatever the noise (BENCHMARKS.md) [1]
LINE_MIN_SHARE = 0.01

#: new ensemble passages between two timings of the ensemble (a timing with its bootstrap
#: costs about 20 ms) [1]
ENSEMBLE_EVERY = 96

#: the impact tracker runs while the single passages of this much recent stream are fewer
#: than MIN_DETECTION_RATE of its ball passes (or than 6): a clean stream does not pay for
#: it [s]
TRACK_SECONDS = 2.0

#: once the squared envelope spans its 10 s, the impact tracker (the costly part of a
#: stream without single passages: a healthy bearing, mostly) runs only while the
#: ball-pass line stands this high; the ensemble's estimate needs LINE_DB anyway [dB]
LINE_GATE_DB = LINE_DB - 3.0
#: stream time between two looks at the ball-pass line for the gate [s]
LINE_GATE_SECONDS = 1.0

#: a window whose passages are fewer than this share of the ball passes it spans rests on
#: the few passages the detector could resolve: through a resonant chain or in noise those
#: are often the wrong ones (BENCHMARKS.md, issue 12) [1]
MIN_DETECTION_RATE = 0.5

#: impacts whose median sharpness (after equalisation) is under this were smeared by a
#: chain the equaliser could not undo (a heavily damped or a low mode, noise): flat sensors
#: give 0.8-1.0; over the chain grid 49% of the runs more than 10% off and 2.6% of those
#: within 5% were under it (BENCHMARKS.md) [1]
CHAIN_SHARPNESS = 0.6

#: an average flight (the newest RING_PASSES passages' spike-filtered signals aligned on D)
#: that dips deeper than this share of its impact rings with a chain not undone: the
#: passages' D lies on a later cycle of it (:func:`flight_ring`). Flat general-model flights
#: stay under 0.2; over the general model's chain grid (51.2 kHz) 0.36 flagged 30 of the 58
#: runs more than 10% off and none within 5% (BENCHMARKS.md) [1]
RING_SHARE = 0.36
#: passages averaged for that test [1]
RING_PASSES = 128
#: the flight it searches starts this long after A and ends this long before D [s], or
#: RING_DAQ_SAMPLES of the stream's own samples where those are longer: the DAQ's
#: anti-aliasing spreads A's fall and the impact over a few of its samples (at 25.6 kHz
#: the shorter margins flagged 14 runs within 5%, these none)
RING_AFTER_A = 160e-6
RING_BEFORE_D = 40e-6
RING_DAQ_SAMPLES = (8, 3)

#: a window whose 90th percentile A-to-D time exceeds this many times its median carries
#: FLAG_SCATTER (from SCATTER_MIN_PASSES passages). Flat general-model streams reach 1.9
#: (clean and with noise of a tenth of the impact); behind 5 kHz modes in noise a 4.5 mm
#: spall's passages split between its flight and the ring 10-30 samples after A (-50 to
#: -78%): over the general model's chain grid 2.5 flagged 11 runs more than 10% off and
#: none within 10% (BENCHMARKS.md) [1]
SCATTER_RATIO = 2.5
SCATTER_MIN_PASSES = 10
#: a window whose median width's 95% interval spans more than this share of the median
#: carries FLAG_SCATTER too: the passages do not pin the width to it. A 1 mm spall under
#: a 110 kg ring at 20 rps splits its passages between the first impact (75 us after A)
#: and an event 56 us later, about half each: its median read +2.2% or +17.4% by a
#: passage or two, with an interval of 13-15% either way (the chain grids at 51.2 and
#: 25.6 kHz: of 2963 unflagged passage-based runs, 26 of the 83 more than 10% off caught
#: and 54 within 5% flagged, mostly 10 rps in noise with 55-70 passages; the flat table
#: at 51.2 kHz 1, the noise grids 0) (BENCHMARKS.md) [1]
SCATTER_INTERVAL = 0.1

#: relative difference of the single passages' median A-to-D time and the ensemble's
#: (resolved, its impact sharp) beyond which FLAG_DISAGREE is set (and, see
#: SWITCH_PASSAGES, the ensemble's width taken) [1]. Where both time the same events they
#: agree to 0.5%; behind an 8 kHz mount in noise (impact-to-noise ratio 3) a 3 mm
#: spall's passages took the de-stress's ring for D (248 us against the ensemble's 1922
#: us: -74%, unflagged before; the ensemble +1.5%); ensembles smeared by the mount
#: (sharpness 0.57-0.66) read 23-77% short where the passages were right
DISAGREE_SHARE = 0.1
#: a disagreeing ensemble gives the estimate (else the passages do, flagged) once it
#: averages this many passages [1] (its noise down 16 times): over the chain noise grid
#: (10 s, the check's ensemble of 4 s: 127-560 passages) every ensemble taken at an
#: impact-to-noise ratio of 3 read within 4.4% where the passages had read 12-86% off;
#: in the 2 s chain grid ensembles of 56-239 passages behind a gear mount at 25.6 kHz
#: read 14-49% wide where the passages were within 7% (BENCHMARKS.md)
SWITCH_PASSAGES = 256
#: a resolved ensemble's estimate stands for this long [s] where the next ones do not
#: resolve (FLAG_HELD), at the same load and method (a width is the spall's at any speed)
HOLD_SECONDS = 30.0
#: the ensemble checks the single passages while their median impact is under this many
#: noise stds, or wherever the stream's inverse undid its modes only in part (its poles
#: moved for the noise): behind an 8 kHz mode at an impact-to-noise ratio of 9 the
#: impacts stood 9.7 stds high and a 0.75 mm spall's passages took a cycle of the ring
#: the moved poles leave for D (+44%, unflagged until 2026-12-23; the check's ensemble,
#: timed with those poles undone, +1.9%) [1]
CROSS_SNR = 8.0
#: for that check the tracker runs CROSS_SECONDS of every CROSS_EVERY of stream [s]: its
#: ensemble keeps the passages between (running it throughout took a stream at an
#: impact-to-noise ratio of 9 from 3% to 7% of a core)
CROSS_SECONDS = 4.0
CROSS_EVERY = 60.0

#: where the stream's own fit undid no mode but the impacts' average rings with a light pole
#: pair (:attr:`~spall_estimator.detection.equaliser.BlindEqualiser.sync_ring`) whose ring
#: explains at least this share of the average's decay, the ensemble is timed again with
#: that pair undone (its inverse applied to the aligned passages, which stay aligned on the
#: ringing stream: undone in the stream the ring took the impacts into the noise). Behind a
#: 10 kHz mount in noise (impact-to-noise ratio 2) the averages gave shares of 0.26-0.31,
#: under SYNC_MIN_SHARE, and the ringing ensemble timed D a quarter of the ring's period
#: late (1.5 mm, 110 kg, 40 rps: 154.8 us, +8.0%; undone 132.4 us, +0.3%, the flat sensor's
#: passages 134.8 us) (BENCHMARKS.md, issue 16) [1]. Where the fit's modes were undone in
#: part (their poles moved for the noise), the moved poles are undone the same way
UNRING_SHARE = 0.2
#: the timing with the ring undone stands where its bootstrap agrees with itself: at least
#: UNRING_AGREE[1] of the resamples within UNRING_AGREE[0] of their median, their robust
#: spread (interquartile range / 1.349) within the ensemble's ``max_spread`` of the A-to-D
#: time (the undone impact is less deep, and a few resamples take a later bounce for D) [1]
UNRING_AGREE = (0.05, 0.9)

#: the rate the detector works at [Hz]: the stream is resampled to it (after the chain's
#: equalisation, at the stream's own rate), so the detector's time scales, designed and
#: validated at this rate, are the same in seconds whatever the DAQ's rate
WORK_RATE = 51200.0

#: ball-pass periods of de-stress without a passage before the stream is taken for one
#: whose balls do not fly (not merely one that has just started) [1]
QUIET_PERIODS = 20

#: the estimator is validated from 25600 Hz up (BENCHMARKS.md); below it a sample lasts
#: longer than the flights near the lower bound and every estimate carries FLAG_RATE_LOW [Hz]
MIN_VALIDATED_RATE = 25000.0

SPEED_RANGE_HZ = (0.5, 500.0)
#: a spike that is not sharp is the corner of a re-loading (no flight) only while, read as
#: an impact, it would put the width within this factor of the lower bound [1]; the
#: corners of the general model's non-flying or barely flying balls read 1.1-1.6 times
#: the bound, while a sensor resonating at 6 kHz or below turns the impacts of wider
#: spalls into spikes as broad
CORNER_WIDTH_FACTOR = 1.7
#: a window whose passages' median sharpness is from RELOAD_SHARPNESS up to CHAIN_SHARPNESS
#: (blunt as the broad trough of a ball's re-loading, not as an impact smeared by a low
#: mode, 0.35-0.5), whose passages are one population (at least 6) and whose width is under
#: RELOAD_WIDTH_FACTOR lower bounds timed that trough after an impact the chain did not
#: pass: at 25.6 kHz the DAQ's anti-aliasing takes the spike of a ball that barely flies (a
#: sample long at 51.2 kHz), and D lands on the re-loading, 80-200 us later (1 mm / 40 kg
#: and 1.5 mm / 110 kg at 40 rps read 1.44 and 2.12 mm, sharpness 0.55 and 0.52). The
#: estimate is then ``flight_unresolved``: at most the width read, the upper end of its
#: 95% interval (D is the re-loading after the impact, or the impact itself, blunted: the
#: phenomenological source's impacts at 25.6 kHz read 0.59-0.6 and their widths within
#: 1%) (BENCHMARKS.md) [1]
RELOAD_SHARPNESS = 0.5
RELOAD_WIDTH_FACTOR = 2.5


def _segments(bearing: Bearing, shaft_hz: float, load: float, width: float
              ) -> tuple[float, float]:
    """(t_B - t_A, t_D - t_C) of the reduced model's passage [s]."""
    t_imp = float(cf.tti_from_width(bearing, width, shaft_hz, load, 'polar-exact'))
    dt = 0.1e-6
    resp = reduced_passage(bearing, shaft_hz, load, width,
                           duration=cf.disconnection_time(bearing, shaft_hz, load)
                           + t_imp + 200e-6, dt=dt)
    a = resp.acceleration
    n_c = int(resp.t_impact / dt)

    def refine(i: int, sign: float) -> float:
        if 0 < i < len(a) - 1:
            y0, y1, y2 = sign * a[i - 1], sign * a[i], sign * a[i + 1]
            den = y0 - 2 * y1 + y2
            return (i + (0.5 * (y0 - y2) / den if den else 0.0)) * dt
        return i * dt

    # D: the extreme of the impact itself, its first minimum after the contact starts
    # (not the slower re-loading as the ball rolls out)
    tail = a[n_c:]
    dips = np.flatnonzero((tail[1:-1] < tail[:-2]) & (tail[1:-1] <= tail[2:])) + 1
    i_d = int(dips[0]) if dips.size else int(np.argmin(tail))
    t_a = refine(int(np.argmax(a[:n_c])), 1.0)
    t_d = refine(n_c + i_d, -1.0)
    return resp.t_disconnect - t_a, t_d - resp.t_impact


@dataclass(frozen=True)
class TimingModel:
    """
    A-to-D time against spall width at one operating point, for one method.

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param method: width expression for B-to-C.
    :param widths: tabulated widths [m], from the lower bound to the floor limit.
    :param tti_ad: forward model ``t_AD`` at those widths [s], increasing.
    :param t_floor: time-to-impact at which the ball reaches the floor [s].
    """

    bearing: Bearing
    shaft_hz: float
    radial_load: float
    method: str
    widths: npt.NDArray[np.float64] = field(repr=False)
    tti_ad: npt.NDArray[np.float64] = field(repr=False)
    lower_bound: float
    floor_width: float

    @property
    def window(self) -> tuple[float, float]:
        """Physically possible A-to-D times ``(min, max)`` [s]."""
        return float(self.tti_ad[0]), float(self.tti_ad[-1])

    def width(self, tti_ad: float) -> tuple[float, tuple[str, ...]]:
        """
        Width of one measured A-to-D time.

        :param tti_ad: ``t_D - t_A`` [s].
        :returns: ``(width [m], flags)``; below the narrowest disconnecting spall the
            width is the lower bound (an upper limit), beyond the floor limit it is
            the floor limit (a lower limit).
        """
        widths, flags = self.widths_of([tti_ad])
        return widths[0], flags[0]

    def widths_of(self, tti_ad: Iterable[float]
                  ) -> tuple[list[float], list[tuple[str, ...]]]:
        """
        Widths of many measured A-to-D times, as :meth:`width` gives them one by one.

        :param tti_ad: ``t_D - t_A`` of each passage [s].
        :returns: ``(widths [m], flags of each)``.
        """
        t = np.asarray(list(tti_ad), dtype=float)
        widths = np.interp(t, self.tti_ad, self.widths).tolist()  # clamps to the ends
        lo, hi = self.window
        flags = [(FLAG_BELOW_BOUND,) if v < lo else (FLAG_BEYOND_FLOOR,) if v > hi else ()
                 for v in t.tolist()]
        return widths, flags


#: the tables are made at speeds this many to an octave apart (0.995%), on a grid through
#: 10 Hz (so 5, 10, 20, 40 Hz are nodes), and interpolated linearly in log speed between two
#: nodes: over 5-100 Hz and 14-110 kg a table between nodes reads the widths of the table
#: made at its own speed to 1e-5-8e-5 (median), 8e-4 at worst near the lower bound, which
#: is the table's own grain (two tables 0.01% of speed apart differ as much) [1]
SPEED_NODES_PER_OCTAVE = 70
#: the node the grid is laid through [Hz]
SPEED_NODE_ORIGIN = 10.0
#: node tables kept: one takes about 22 ms to make and 6 kB to keep; a shaft sweeping from
#: 0.5 to 500 Hz crosses 700 nodes, a 3% drift 3-4 (a drifting noisy node, making a table
#: per 0.05% of speed, spent half a core on them before the interpolation) [1]
MODELS_KEPT = 1024


@lru_cache(maxsize=MODELS_KEPT)
def _node_table(bearing: Bearing, node: int, radial_load: float, method: str
                ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64],
                           npt.NDArray[np.float64]]:
    """
    Forward model at one node of the speed grid, on its raw width grid (cached).

    :param bearing: the bearing.
    :param node: index of the node; its speed is ``SPEED_NODE_ORIGIN 2^(node / N)`` with
        ``N`` :data:`SPEED_NODES_PER_OCTAVE` [Hz].
    :param radial_load: radial load [N].
    :param method: one of :data:`ESTIMATOR_METHODS`.
    :returns: ``(widths [m], t_BC [s], t_AD [s])``, 240 widths from the lower bound to the
        floor limit (``t_BC`` is not positive where the ball does not disconnect).
    """
    shaft_hz = _node_speed(node)
    lb = cf.lower_bound(bearing, shaft_hz, radial_load)
    try:
        w_floor = cf.floor_limit(bearing, shaft_hz, radial_load, method='cartesian')
    except DomainError:
        w_floor = 20.0 * lb
    w_floor = min(w_floor, 0.9 * bearing.ball_diameter * 2.0)
    # the segments A-B and C-D vary slowly with the width: a coarse grid, interpolated
    coarse = lb + (w_floor - lb) * np.linspace(0.0, 1.0, 14) ** 1.5
    coarse[0] = lb * 1.02
    seg = np.array([sum(_segments(bearing, shaft_hz, radial_load, w)) for w in coarse])
    fine = lb + (w_floor - lb) * np.linspace(0.0, 1.0, 240) ** 1.5
    fine[0] = lb
    t_bc = np.asarray(cf.tti_from_width(bearing, fine, shaft_hz, radial_load, method),
                      dtype=float)
    return fine, t_bc, t_bc + np.interp(fine, coarse, seg)


def _node_speed(node: int) -> float:
    """Speed of a node of the table grid [Hz]."""
    return SPEED_NODE_ORIGIN * 2.0 ** (node / SPEED_NODES_PER_OCTAVE)


def timing_model(bearing: Bearing, shaft_hz: float, radial_load: float,
                 method: str = DEFAULT_METHOD) -> TimingModel:
    """
    Tabulate the forward model of an operating point.

    The table is the node tables' (:data:`SPEED_NODES_PER_OCTAVE`, cached) interpolated to
    the speed, the node's own at a node (0.24 ms; :class:`SpallEstimator` keeps its own).

    :param bearing: the bearing.
    :param shaft_hz: shaft speed [Hz], positive.
    :param radial_load: radial load [N].
    :param method: one of :data:`ESTIMATOR_METHODS`.
    :returns: the table.
    :raises ValueError: for an unknown method or a speed that is not a positive number.
    """
    if method not in ESTIMATOR_METHODS:
        known = ', '.join(ESTIMATOR_METHODS)
        raise ValueError(f'unknown method {method!r}: use one of {known}')
    if not (math.isfinite(shaft_hz) and shaft_hz > 0.0):
        raise ValueError(f'shaft speed must be a positive number of hertz, got {shaft_hz!r}')
    x = SPEED_NODES_PER_OCTAVE * math.log2(shaft_hz / SPEED_NODE_ORIGIN)
    node = math.floor(x + 1e-9)
    share = x - node
    fine, t_bc, t_ad = _node_table(bearing, node, radial_load, method)
    if share > 1e-9:
        fine_2, t_bc_2, t_ad_2 = _node_table(bearing, node + 1, radial_load, method)
        fine = fine + share * (fine_2 - fine)
        t_bc = t_bc + share * (t_bc_2 - t_bc)
        t_ad = t_ad + share * (t_ad_2 - t_ad)
    # the table starts at the narrowest spall the method lets disconnect (its t_BC > 0;
    # Eq. 14 for the Cartesian forms, a little wider for polar-exact) and must increase
    start = int(np.argmax(t_bc > 0.0)) - 1 if np.any(t_bc > 0.0) else 0
    start = max(start, 0)
    w_tab, t_tab = fine[start:], t_ad[start:]
    keep = np.ones(t_tab.size, dtype=bool)
    keep[1:] = t_tab[1:] > np.maximum.accumulate(t_tab)[:-1]
    w_tab, t_tab = w_tab[keep], t_tab[keep]
    return TimingModel(bearing, float(shaft_hz), float(radial_load), method,
                       w_tab, t_tab, float(w_tab[0]), float(w_tab[-1]))


class PassageEstimate(NamedTuple):
    """
    One passage and its width (a named tuple: a stream makes thousands).

    :param t_a: time of A [s].
    :param t_d: time of D [s].
    :param width: spall width [m].
    :param flags: flags of this passage.
    :param shaft_hz: speed used [Hz].
    :param peak_a: de-stress amplitude [m/s^2].
    :param peak_d: impact amplitude (its sharp part) [m/s^2].
    """

    t_a: float
    t_d: float
    width: float
    flags: tuple[str, ...]
    shaft_hz: float
    peak_a: float = math.nan
    peak_d: float = math.nan
    sharpness: float = math.nan

    @property
    def tti_ad(self) -> float:
        """``t_D - t_A`` [s]."""
        return self.t_d - self.t_a


@dataclass(frozen=True)
class Estimate:
    """
    The windowed estimate.

    :param width: median width [m] (NaN before the first passage).
    :param ci: 95% interval of the median [m].
    :param tti_ad: median A-to-D time [s].
    :param n_passes: passages in the window.
    :param n_rejected: passages rejected since the start.
    :param method: width method.
    :param flags: flags that hold now.
    :param impact_peak: median depth of the impacts' sharp part [m/s^2].
    :param chain_modes: resonances of the measurement chain the equaliser undoes.
    :param chain_noise_gain: white-noise gain of the equaliser [1].
    :param chain_ringing: a resonance the average of the impacts shows where the stream's
        decays showed none, left in the stream (``chain_not_equalised``).
    :param chain_tones: machine tones (gear mesh, shaft, electrical) the equaliser's fit
        left out [Hz].
    :param sharpness: median sharpness of the window's impacts [1].
    :param flight_ring: deepest dip of the newest passages' average flight, as a share of
        its impact [1] (:func:`~spall_estimator.detection.detector.flight_ring`; over
        :data:`RING_SHARE`, a ring the equaliser left: ``chain_not_equalised``).
    :param snr: impact-to-noise ratio of the stream after the equaliser: the depth of the
        ensemble's (or, before there is one, the passages' median) impact over the robust
        noise std [1].
    :param basis: :data:`BASIS_PASSAGES` or :data:`BASIS_ENSEMBLE`.
    :param line_db: prominence of the ball-pass line in the squared envelope's spectrum
        [dB] (NaN until it has been looked at).
    :param line_amplitude: that line's size, the square root of its amplitude [m/s^2]
        (NaN until it has been looked at).
    """

    width: float
    ci: tuple[float, float]
    tti_ad: float
    n_passes: int
    n_rejected: int
    method: str
    flags: tuple[str, ...]
    impact_peak: float = math.nan
    chain_modes: tuple[ChainMode, ...] = ()
    chain_noise_gain: float = 1.0
    chain_ringing: tuple[ChainMode, ...] = ()
    chain_tones: tuple[float, ...] = ()
    sharpness: float = math.nan
    flight_ring: float = math.nan
    snr: float = math.nan
    basis: str = BASIS_PASSAGES
    line_db: float = math.nan
    line_amplitude: float = math.nan


@lru_cache(maxsize=16)
def _normal_quantile(p: float) -> float:
    """Quantile of the standard normal distribution (stdlib: scipy.stats is slow per call)."""
    return NormalDist().inv_cdf(p)


def median_interval(values: Iterable[float], level: float = 0.95) -> tuple[float, float, float]:
    """
    Median and a distribution-free confidence interval for it.

    :param values: samples.
    :param level: confidence level, in (0, 1).
    :returns: ``(median, low, high)``; for fewer than 6 values the interval is the range.
    """
    x = sorted(float(v) for v in values)
    n = len(x)
    if n == 0:
        return math.nan, math.nan, math.nan
    med = x[n // 2] if n % 2 else 0.5 * (x[n // 2 - 1] + x[n // 2])
    if n < 6:
        return med, float(x[0]), float(x[-1])
    # the number of values below the median is binomial(n, 1/2): its normal approximation
    z = _normal_quantile(0.5 + level / 2.0)
    k = int(math.floor((n - z * math.sqrt(n)) / 2.0))
    k = max(k, 0)
    return med, float(x[k]), float(x[n - 1 - k])


class SpallEstimator:
    """
    The streaming estimator the node and the command line share.

    :param bearing: the bearing.
    :param sample_rate: expected sample rate [Hz].
    :param radial_load: radial load [N].
    :param method: one of :data:`ESTIMATOR_METHODS`.
    :param window_passes: passages in the sliding window.
    :param window_seconds: also drop passages more than this older than the newest [s]; 0
        for no limit.
    :param settings: detector tuning.
    :param equaliser: tuning of the chain's blind equaliser (enabled by default).
    :param ensemble: tuning of the impact tracker and its ensemble (enabled by default).
    """

    def __init__(self, bearing: Bearing, sample_rate: float, radial_load: float,
                 method: str = DEFAULT_METHOD, window_passes: int = 100,
                 window_seconds: float = 0.0, settings: DetectorSettings | None = None,
                 equaliser: EqualiserSettings | None = None,
                 ensemble: EnsembleSettings | None = None) -> None:
        if method not in ESTIMATOR_METHODS:
            known = ', '.join(ESTIMATOR_METHODS)
            raise ValueError(f'unknown method {method!r}: use one of {known}')
        if window_passes < 1:
            raise ValueError(f'window_passes must be at least 1, got {window_passes!r}')
        if not (window_seconds >= 0.0 and math.isfinite(window_seconds)):
            raise ValueError('window_seconds must be a non-negative number of seconds, got '
                             f'{window_seconds!r}')
        self.bearing = bearing
        self.method = method
        self.sample_rate = float(sample_rate)
        self.radial_load = float(radial_load)
        self.window_seconds = float(window_seconds)
        self._window: deque[PassageEstimate] = deque(maxlen=int(window_passes))
        # the spike-filtered flight before each of the newest passages' D (flight_ring)
        self._shapes: deque[npt.NDArray[np.float64]] = deque(
            maxlen=min(int(window_passes), RING_PASSES))
        # (time [s], unresolvable or not) of the latest passages, rejected ones included
        self._recent: deque[tuple[float, bool]] = deque(maxlen=int(window_passes))
        self.n_rejected = 0
        self._n_found = 0
        self._found_t: deque[float] = deque(maxlen=8192)   # times of recent passages [s]
        self._started: float | None = None
        self.rejections: deque[Rejection] = deque(maxlen=100)
        self._flags: set[str] = set()
        if self.sample_rate < MIN_VALIDATED_RATE:
            self._flags.add(FLAG_RATE_LOW)
        self._speed_hz = math.nan
        self._quiet_since: float | None = None  # stream time since the last passage found
        self._stream_end = math.nan             # stream time of the end of the last frame
        self._models: dict[tuple[float, float, str], TimingModel] = {}
        self._equaliser = BlindEqualiser(self.sample_rate, equaliser)
        self._resampler = StreamResampler(self.sample_rate, WORK_RATE)
        self._origin: float | None = None       # stream time of the first sample kept
        # the detector sees the stream resampled to WORK_RATE; its impact fraction follows
        # the stream's own rate (a DAQ's anti-aliasing takes the depth off the impacts)
        sets = settings or DetectorSettings()
        sets = replace(sets, impact_fraction=impact_fraction_at(sets, self.sample_rate))
        self._detector = EventDetector(self._resampler.fs_out, self._tti_window,
                                       bearing.ball_pass_frequency_outer, sets,
                                       corner_tti=self._corner_tti)
        self._tracker = ImpactTracker(self._resampler.fs_out, self._detector.spike_kernel,
                                      ensemble)
        self._line = BallPassLine(self._resampler.fs_out)
        # (key, timing, ball-pass line [dB], its amplitude [m/s^2]) of the last ensemble
        self._ens: tuple[tuple, EnsembleTiming | None, float, float] = \
            ((), None, math.nan, math.nan)
        self._ens_hz = math.nan                 # mean speed of the ensemble's passages [Hz]
        # (stream time, load and method revision, estimate) of the last resolved ensemble
        self._held: tuple[float, int, Estimate] | None = None
        self._ens_depth: tuple[int, float] = (-1, math.nan)   # (tracker total, depth)
        # (window state, then what _window_stats gives; the median impact peak alone)
        self._stats: tuple = ((),)
        self._peak: tuple[tuple, float] = ((), math.nan)
        # (ensemble timing, timing model, its width, flags and bootstrap interval)
        self._ens_width: tuple = (None, None, math.nan, (), math.nan, math.nan)
        self._changes = 0                       # load or method changes (revision)
        self._gate = (-math.inf, math.nan)      # (stream time, ball-pass line [dB]) of the gate
        self._scale = (math.nan, math.nan)      # (radial load [N], F_c / m_o [m/s^2])
        self._check_load(radial_load)

    # ------------------------------------------------------------ operating point
    def _check_load(self, load: float) -> None:
        ok = math.isfinite(load) and 0.0 < load < 1e7
        if ok:
            try:
                self.bearing.load_distribution(load)
            except ValueError:
                ok = False
        self._flags.discard(FLAG_LOAD_RANGE)
        if not ok:
            self._flags.add(FLAG_LOAD_RANGE)

    def set_radial_load(self, load: float) -> None:
        """
        Change the radial load (the window keeps its times, widths are recomputed).

        :param load: radial load [N].
        """
        self.radial_load = float(load)
        self._check_load(self.radial_load)
        if FLAG_LOAD_RANGE not in self._flags:
            self._reread_window()

    def set_method(self, method: str) -> None:
        """
        Change the width method (the window keeps its times, widths are recomputed).

        :param method: one of :data:`ESTIMATOR_METHODS`.
        """
        if method not in ESTIMATOR_METHODS:
            raise ValueError(f'unknown method {method!r}')
        self.method = method
        self._reread_window()

    def _reread_window(self) -> None:
        """Recompute every width of the window at the current load and method."""
        old = list(self._window)
        self._window.clear()
        for p in old:
            self._window.append(self._estimate_passage(p.t_a, p.t_d, p.shaft_hz, p.peak_a,
                                                       p.peak_d, p.sharpness))
        self._changes += 1

    def _model(self, shaft_hz: float) -> TimingModel:
        key = (shaft_hz, self.radial_load, self.method)
        model = self._models.get(key)
        if model is None:
            if len(self._models) > MODELS_KEPT:
                self._models.clear()
            model = self._models[key] = timing_model(self.bearing, shaft_hz, self.radial_load,
                                                     self.method)
        return model

    def _tti_window(self, shaft_hz: float) -> tuple[float, float]:
        lo, hi = self._model(shaft_hz).window
        # the detector searches a little wider than the physics allows, to see what is out
        return max(0.0, 0.5 * lo), 1.2 * hi + 100e-6

    def _lower_bounds(self, shaft_hz: float, factor: float) -> float:
        """Give ``factor`` times the lower bound, at most the floor limit [m]."""
        model = self._model(shaft_hz)
        return min(factor * model.lower_bound, model.floor_width)

    def _corner_width(self, shaft_hz: float) -> float:
        """Give the widest spall whose not-sharp spike is taken for a corner [m]."""
        return self._lower_bounds(shaft_hz, CORNER_WIDTH_FACTOR)

    def _corner_tti(self, shaft_hz: float) -> float:
        """Give the A-to-D time of :meth:`_corner_width` [s]."""
        model = self._model(shaft_hz)
        return float(np.interp(self._corner_width(shaft_hz), model.widths, model.tti_ad))

    def _estimate_passage(self, t_a: float, t_d: float, shaft_hz: float,
                          peak_a: float = math.nan, peak_d: float = math.nan,
                          sharpness: float = math.nan) -> PassageEstimate:
        width, flags = self._model(shaft_hz).width(t_d - t_a)
        return PassageEstimate(t_a, t_d, width, flags, shaft_hz, peak_a, peak_d, sharpness)

    def warm_up(self, shaft_hz: float) -> None:
        """
        Compile the detector and build the timing model of an operating point now.

        :param shaft_hz: the expected shaft speed [Hz].
        """
        kernels.compile_all()
        if math.isfinite(shaft_hz) and SPEED_RANGE_HZ[0] <= shaft_hz <= SPEED_RANGE_HZ[1] \
                and FLAG_LOAD_RANGE not in self._flags:
            self._model(shaft_hz)

    # --------------------------------------------------------------- streaming
    def reset_stream(self) -> None:
        """Break the sample timeline (a gap, a restart): events restart at the next frame."""
        self._detector.reset()
        self._equaliser.reset()
        self._resampler.reset()
        self._tracker.reset()
        self._origin = None
        self._quiet_since = None

    def process(self, samples: npt.ArrayLike, t0: float, shaft_hz: float | None
                ) -> list[PassageEstimate]:
        """
        Consume one frame.

        :param samples: acceleration [m/s^2].
        :param t0: time of the first sample [s].
        :param shaft_hz: shaft speed [Hz], or None when unknown.
        :returns: the passages completed by this frame.
        :raises ValueError: the samples are not a one-dimensional array of finite numbers;
            the frame is refused before anything of the stream's state changes.
        """
        x = np.asarray(samples, dtype=np.float64)
        if x.ndim != 1:
            raise ValueError(f'samples must be one-dimensional, got shape {x.shape}')
        finite = np.isfinite(x)
        if not finite.all():
            bad = x.size - int(np.count_nonzero(finite))
            first = int(np.argmin(finite))
            raise ValueError(f'{bad} of {x.size} samples are not finite (NaN or infinite), '
                             f'the first at sample {first}: frame refused')
        for flag in (FLAG_SPEED_MISSING, FLAG_SPEED_RANGE):
            self._flags.discard(flag)
        if shaft_hz is None or not math.isfinite(shaft_hz):
            self._flags.add(FLAG_SPEED_MISSING)
            self.reset_stream()
            return []
        if not SPEED_RANGE_HZ[0] <= shaft_hz <= SPEED_RANGE_HZ[1]:
            self._flags.add(FLAG_SPEED_RANGE)
            self.reset_stream()
            return []
        if FLAG_LOAD_RANGE in self._flags:
            self.reset_stream()
            return []
        self._speed_hz = float(shaft_hz)
        if self._quiet_since is None:
            self._quiet_since = float(t0)
        self._stream_end = float(t0) + x.size / self.sample_rate
        if self._origin is None:
            self._origin = float(t0)
        y = self._resampler.process(self._equaliser.process(
            x, self.bearing.ball_pass_frequency_outer(float(shaft_hz))))
        found, rejected = self._detector.process(y, self._origin, float(shaft_hz))
        if found:
            # the impacts, for the equaliser's average of their decays (its input samples)
            self._equaliser.add_impacts([(p.t_d - self._origin) * self.sample_rate
                                         for p in found])
        i0, fresh = self._detector.fresh
        self._found_t.extend(p.t_d for p in found)
        if self._started is None:
            self._started = float(t0)
        checking = self._cross_checking() and \
            (self._stream_end - self._started) % CROSS_EVERY < CROSS_SECONDS
        tracking = bool(fresh.size) and self._tracking(float(shaft_hz))
        if fresh.size and (tracking or checking):
            self._line.process(fresh)
            if self._line_allows(float(shaft_hz)):
                tr = self._tracker
                seen = tr.total
                tr.process(i0, fresh, self._detector.time_origin, float(shaft_hz),
                           self.bearing.ball_pass_frequency_outer(float(shaft_hz)),
                           self._tti_window(float(shaft_hz))[1])
                if tracking and tr.total > seen:
                    # single passages too few: the tracked impacts show the chain's ring
                    t = tr.times()[-min(tr.total - seen, tr.count):]
                    self._equaliser.add_impacts((t - self._origin) * self.sample_rate)
        if found:
            self._quiet_since = self._stream_end
        self.n_rejected += len(rejected)
        self._n_found += len(found)
        self.rejections.extend(rejected)
        self._recent.extend(sorted([(r.t, r.reason in UNRESOLVED) for r in rejected]
                                   + [(p.t_d, False) for p in found]))
        out = []
        if found:
            # one speed per frame: the passages' widths in one table lookup
            widths, flags = self._model(float(shaft_hz)).widths_of(p.tti_ad for p in found)
            out = [PassageEstimate(p.t_a, p.t_d, w, f, p.shaft_hz, p.peak_a, p.peak_d,
                                   p.sharpness)
                   for p, w, f in zip(found, widths, flags)]
        self._window.extend(out)
        self._shapes.extend(self._detector.shapes)
        if self.window_seconds > 0 and self._recent:
            oldest = self._recent[-1][0] - self.window_seconds
            while self._window and self._window[0].t_d < oldest:
                self._window.popleft()
            while self._recent and self._recent[0][0] < oldest:
                self._recent.popleft()
        return out

    @property
    def revision(self) -> int:
        """Count that changes whenever the estimate may have: passages, ensemble, load, method."""
        return self._n_found + self.n_rejected + 1000003 * (
            self._tracker.total // ENSEMBLE_EVERY) + 10 ** 12 * self._changes

    @property
    def shaft_hz(self) -> float:
        """Shaft speed of the latest frame [Hz] (NaN before the first)."""
        return self._speed_hz

    @property
    def passes(self) -> list[PassageEstimate]:
        """Passages in the window, oldest first."""
        return list(self._window)

    def estimate(self) -> Estimate:
        """
        Compute the current windowed estimate.

        :returns: median width, its 95% interval, median A-to-D time, counts and flags.
        """
        widths, med, lo, hi, tti, sharpness, tail, ring = self._window_stats()
        flags = set(self._flags)
        eq = self._equaliser
        if (eq.fits and not eq.undone) or sharpness < CHAIN_SHARPNESS or ring > RING_SHARE:
            flags.add(FLAG_CHAIN)
        if len(widths) >= SCATTER_MIN_PASSES and \
                (tail > SCATTER_RATIO * tti or hi - lo > SCATTER_INTERVAL * med):
            flags.add(FLAG_SCATTER)
        if len(widths) >= 6 and self._speed_hz > 0:
            span = self._window[-1].t_d - self._window[0].t_d
            passes = span * self.bearing.ball_pass_frequency_outer(self._speed_hz) + 1.0
            if len(widths) < MIN_DETECTION_RATE * passes:
                flags.add(FLAG_LOW_DETECTION)
        trusted = len(widths) >= 6 and FLAG_LOW_DETECTION not in flags
        ens, line, amplitude = (None, math.nan, math.nan) if trusted else self._ensemble()
        check = None
        if trusted and self._cross_checking():
            # impacts near the noise: the tracked impacts' ensemble checks the single
            # passages; an ensemble whose impact is not sharp was smeared by the chain, and
            # is no evidence against them, unless it is as sharp as they are (and over
            # CHAIN_SHARPNESS): behind a mode undone in part, broad impacts (the pheno
            # source's) gave passages of 0.66-0.69 a ring cycle late (+6-9%, unflagged
            # until 2026-12-23) and an ensemble, timed with the moved poles undone, of
            # 0.69-0.70, right
            check = self._ensemble()[0]
            need = self._detector.settings.impact_sharpness
            if math.isfinite(sharpness):
                need = min(need, max(sharpness, CHAIN_SHARPNESS))
            if check is not None and check.resolved and check.sharpness >= need and \
                    abs(check.tti_ad - tti) > DISAGREE_SHARE * tti:
                flags.add(FLAG_DISAGREE)
            else:
                check = None
        chain = {'chain_modes': eq.modes, 'chain_noise_gain': eq.noise_gain,
                 'chain_ringing': eq.ringing,
                 'chain_tones': tuple(float(f) for f in eq.tones),
                 'sharpness': sharpness, 'flight_ring': ring, 'snr': self._snr(ens),
                 'line_db': line, 'line_amplitude': amplitude}
        # most passages too short to resolve, or balls that unload the ring once a
        # ball-pass period and are never seen to strike (dual point contact, or a flight
        # so short that its impact stays in the noise): at most the width whose A-to-D
        # time is the corner's, not the lower bound (a spall 13% over it flies 14 us)
        unresolved = bool(self._recent) and \
            sum(u for _, u in self._recent) > len(self._recent) / 2
        dual_contact = not widths and self._quiet_periods() >= QUIET_PERIODS \
            and self._detector.destress_snr >= self._detector.settings.destress_clear_sigma
        periodic = line >= LINE_DB
        held = self._held_estimate() if not trusted else None
        # (from the detector's few passages too, unless an ensemble gives the estimate)
        reloading = len(widths) >= 6 and check is None and FLAG_SCATTER not in flags and \
            not (ens is not None and ens.resolved and periodic) and held is None and \
            RELOAD_SHARPNESS <= sharpness < CHAIN_SHARPNESS and self._speed_hz > 0 and \
            med < self._lower_bounds(self._speed_hz, RELOAD_WIDTH_FACTOR)
        bound = None
        if unresolved or dual_contact:
            bound = self._corner_width(self._speed_hz) if self._speed_hz > 0 else math.nan
        elif reloading:
            # D at the re-loading, after the impact, or at the impact itself blunted: the
            # width is at most what the passages read
            bound = hi if math.isfinite(hi) else med
        if bound is not None:
            flags.add(FLAG_UNRESOLVED)
            return Estimate(bound, (0.0, bound), tti, len(widths), self.n_rejected,
                            self.method, tuple(sorted(flags)), self._impact_peak(), **chain)
        if check is not None and check.count >= SWITCH_PASSAGES:
            # a sharp ensemble of many passages that disagrees: the passages timed another
            # event for D (the de-stress's ring behind a mount); its width, and the flag
            return self._ensemble_estimate(check, flags, chain)
        if ens is not None and ens.resolved and periodic:
            result = self._ensemble_estimate(ens, flags, chain)
            if FLAG_UNRESOLVED not in result.flags:
                self._held = (self._stream_end, self._changes, result)
            return result
        if held is not None:
            # single passages too few to trust, the newest ensemble not resolved: the last
            # one that was stands (else noise_unresolved, or the few passages, flagged)
            return replace(held, flags=tuple(sorted(set(held.flags) | {FLAG_HELD})),
                           snr=chain['snr'], line_db=line, line_amplitude=amplitude)
        # a line far smaller than a spall's unloading is a smooth load variation at the
        # ball-pass frequency (a healthy bearing's varying compliance), not hidden impacts
        strong = chain['line_amplitude'] >= LINE_MIN_SHARE * self._destress_scale()
        if ens is not None and ens.count >= self._tracker.settings.min_passages and periodic \
                and strong:
            # impacts repeat at the ball-pass period, but even the ensemble of many
            # passages cannot time their events: no width
            flags.add(FLAG_NOISE)
            flags.discard(FLAG_LOW_DETECTION)
            return Estimate(math.nan, (math.nan, math.nan), math.nan, ens.count,
                            self.n_rejected, self.method, tuple(sorted(flags)),
                            self._impact_peak(), **chain)
        if len(widths) < 6:
            flags.add(FLAG_FEW)
        if widths:
            n = len(widths)
            for flag in (FLAG_BELOW_BOUND, FLAG_BEYOND_FLOOR):
                if sum(flag in p.flags for p in self._window) > n / 2:
                    flags.add(flag)
        return Estimate(med, (lo, hi), tti, len(widths), self.n_rejected, self.method,
                        tuple(sorted(flags)), self._impact_peak(), **chain)

    def _held_estimate(self) -> Estimate | None:
        """Give the last resolved ensemble's estimate while it may stand (HOLD_SECONDS)."""
        if self._held is None:
            return None
        at, changes, est = self._held
        if changes != self._changes or not self._stream_end - at <= HOLD_SECONDS:
            return None
        return est

    def _tracking(self, shaft_hz: float) -> bool:
        """Whether the tracker is needed now: recent single passages are too few [bool]."""
        if not self._tracker.settings.enabled:
            return False
        now = self._stream_end
        while self._found_t and self._found_t[0] < now - TRACK_SECONDS:
            self._found_t.popleft()
        span = min(TRACK_SECONDS, now - self._started)
        passes = span * self.bearing.ball_pass_frequency_outer(shaft_hz)
        return len(self._found_t) < max(6.0, MIN_DETECTION_RATE * passes)

    def _cross_checking(self) -> bool:
        """Whether the tracker checks the single passages: weak impacts, or a ring left [bool]."""
        noise = self._detector.noise
        return self._tracker.settings.enabled and bool(noise) and bool(self._window) and \
            (self._poles_moved() or self._impact_peak() < CROSS_SNR * noise)

    def _poles_moved(self) -> bool:
        """Whether the stream's inverse undid its modes only in part (poles moved) [bool]."""
        eq = self._equaliser
        return bool(eq.modes) and (eq.den.size > 1 or eq.moved.size > 1)

    def _line_allows(self, shaft_hz: float) -> bool:
        """Whether the ball-pass line (or too short an envelope to tell) lets the tracker run."""
        if not self._line.full:
            return True
        if not self._gate[0] <= self._stream_end < self._gate[0] + LINE_GATE_SECONDS:
            line = self._line.line_db(self.bearing.ball_pass_frequency_outer(shaft_hz))
            self._gate = (self._stream_end, line)
        return not self._gate[1] < LINE_GATE_DB

    def _ensemble(self) -> tuple[EnsembleTiming | None, float, float]:
        """
        Give the ensemble's timing, the ball-pass line [dB] and its amplitude [m/s^2].

        All are recomputed every :data:`ENSEMBLE_EVERY` passages.
        """
        tr = self._tracker
        if tr.count == 0 or not self._speed_hz > 0:
            return None, math.nan, math.nan
        since = -math.inf
        if self.window_seconds > 0:
            since = float(tr.times()[-1]) - self.window_seconds
        key = (tr.total // ENSEMBLE_EVERY, self._speed_hz if tr.count < ENSEMBLE_EVERY else 0,
               since)
        if self._ens[0] == key:
            return self._ens[1:]
        # the passages taken near today's speed, their flights timed and read at their own
        # mean speed (a flight's time goes as the inverse of the speed: the harmonic mean)
        near = self._speed_hz
        segs = tr.passages(since, near)
        timing = None
        if segs.shape[0] >= 2:
            self._ens_hz = float(1.0 / np.mean(1.0 / tr.speeds(since, near)))
            timing = self._unrung(self._time_passages(
                segs, 1.0, scores=tr.scores(since, near), search=tr.window,
                nulls=tr.null_passages(since, near)), segs)
        ball_pass = self.bearing.ball_pass_frequency_outer(self._speed_hz)
        line = self._line.line_db(ball_pass)
        self._ens = (key, timing, line, self._line.line_amplitude(ball_pass))
        return self._ens[1:]

    def _time_passages(self, segs: npt.NDArray[np.float64], noise_gain: float,
                       **tests) -> EnsembleTiming:
        """
        Time A and D on aligned passages read at the ensemble's speed.

        :param segs: the passages ``(count, samples)`` [m/s^2].
        :param noise_gain: the stream's noise std in them over the detector's [1].
        :param tests: the alignment's tests (``scores``, ``search``, ``nulls``) of
            :func:`~spall_estimator.detection.ensemble.time_ensemble`.
        :returns: the timing.
        """
        tr, det = self._tracker, self._detector
        return time_ensemble(segs, tr.pre, tr.fs, det.time_events,
                             self._tti_window(self._ens_hz), det.spike_kernel,
                             det.settings.impact_fraction, tr.settings,
                             noise=(det.noise or 0.0) * noise_gain,
                             rows_timer=det.time_first_impacts, **tests)

    def _unrung(self, timing: EnsembleTiming, segs: npt.NDArray[np.float64]
                ) -> EnsembleTiming:
        """
        Time a resolved ensemble again with the ring the equaliser left undone.

        That ring is the average's light pole pair where the stream's fit undid no mode
        and the pair explains at least :data:`UNRING_SHARE` of the average's decay, or,
        where the fit's modes were undone only in part (their poles moved to a damping the
        stream's noise allows, ``BlindEqualiser.den``), the moved poles: the ensemble's
        noise is down by the square root of its count. The alignment's tests stay those
        of the ringing passages; the A-to-D time, its bootstrap and the impact's sharpness
        are the undone ones' where D comes earlier by at most the ring's period and they
        agree with themselves (:data:`UNRING_AGREE`).

        :param timing: the ensemble's timing on the passages as aligned.
        :param segs: those passages ``(count, samples)`` [m/s^2].
        :returns: the timing, its A-to-D time, bootstrap and sharpness from the undone
            passages where those stand, else ``timing`` itself.
        """
        eq = self._equaliser
        tr = self._tracker
        if not timing.resolved:
            return timing
        causal = True
        if eq.modes:
            # the stream's inverse moved the poles for the noise: their ring is left
            # (causal, or by their gain alone in the zero-phase stage)
            if not self._poles_moved():
                return timing
            causal = eq.den.size > 1
            left = [complex(p) for p in np.roots(eq.den if causal else eq.moved)
                    if p.imag > 0.0]
            if not left:
                return timing
        else:
            ring = eq.sync_ring
            if ring is None or ring[2] < UNRING_SHARE:
                return timing
            left = [ring[1]]
        # the poles at the stream's rate, moved to the rate the passages are at
        poles = [complex(np.exp(complex(np.log(p)) * self.sample_rate / tr.fs)) for p in left]
        period = max(2.0 * math.pi / abs(complex(np.log(p)).imag * tr.fs) for p in poles)
        taps = inverse_fir(poles)
        if causal:
            # the FIR along each passage from rest, in whole columns (lfilter along an
            # axis loops over the rows in Python: 15 ms for 1000 passages)
            rows = taps[0] * segs
            for j in range(1, taps.size):
                rows[:, j:] += taps[j] * segs[:, :-j]
        else:
            # the gain the zero-phase stage gave (the moved poles' resonance), undone by
            # its inverse, zero phase too
            half = max(int(round(eq.delay * tr.fs / self.sample_rate)), 1)
            f = np.arange(half + 1) * tr.fs / (2 * half)
            taps = zero_phase_fir(np.abs(fir_response(taps, tr.fs, f)), half)
            rows = np.zeros_like(segs)
            n = segs.shape[1]
            for j in range(taps.size):
                k = j - half    # output column c takes input column c + k
                if abs(k) < n:
                    rows[:, max(-k, 0):n - max(k, 0)] += taps[j] * segs[:, max(k, 0):
                                                                        n - max(-k, 0)]
        undone = self._time_passages(rows, float(np.sqrt(taps @ taps)))
        boot = np.asarray(undone.tti_boot)
        q1, q2, q3 = np.percentile(boot, [25, 50, 75])
        near, share = UNRING_AGREE
        # a ring left in a causal chain delays the impact's extreme, by less than its
        # period: undone, D comes that much earlier or stays (a sample's jitter either way);
        # a D later than that is another event
        step = 1.0 / tr.fs
        # (a zero-phase ring lies on both sides of the impact: D a cycle either way)
        earlier = timing.tti_ad - period - step <= undone.tti_ad \
            <= timing.tti_ad + (step if causal else period + step)
        agrees = (earlier and undone.where == 0
                  and undone.destress_snr >= tr.settings.destress_snr
                  and (q3 - q1) / 1.349 <= tr.settings.max_spread * undone.tti_ad
                  and float(np.mean(np.abs(boot - q2) <= near * q2)) >= share)
        if not agrees:
            return timing
        return replace(timing, tti_ad=undone.tti_ad, tti_boot=undone.tti_boot,
                       sharpness=undone.sharpness)

    def _ensemble_estimate(self, ens: EnsembleTiming, flags: set[str], chain: dict
                           ) -> Estimate:
        """Give the estimate from the ensemble: its width, the bootstrap's 95% interval."""
        model = self._model(self._ens_hz)
        flags.discard(FLAG_LOW_DETECTION)
        flags.discard(FLAG_FEW)
        # the single passages' sharpness is that of the few the noise let through: the
        # ensemble's own impact (a chain not undone smears it) and the equaliser's verdict
        # stand instead
        flags.discard(FLAG_CHAIN)
        flags.discard(FLAG_SCATTER)
        if (self._equaliser.fits and not self._equaliser.undone) or \
                ens.sharpness < CHAIN_SHARPNESS:
            flags.add(FLAG_CHAIN)
        chain = dict(chain, sharpness=ens.sharpness)
        if ens.sharpness < self._detector.settings.impact_sharpness and \
                ens.tti_ad <= self._corner_tti(self._ens_hz):
            # as for a single passage: a broad spike this soon after A is the corner of the
            # re-loading, the ball does not fly (or too briefly to time)
            flags.add(FLAG_UNRESOLVED)
            bound = self._corner_width(self._ens_hz)
            return Estimate(bound, (0.0, bound), ens.tti_ad, ens.count, self.n_rejected,
                            self.method, tuple(sorted(flags)), self._impact_peak(),
                            basis=BASIS_ENSEMBLE, **chain)
        cached = self._ens_width
        if cached[0] is not ens or cached[1] is not model:
            # once per ensemble and model, not every frame the node asks (the bootstrap's
            # hundred widths and their percentiles were a fifth of a noisy stream's cost)
            width, wflags = model.width(ens.tti_ad)
            boot, _ = model.widths_of(ens.tti_boot)
            lo, hi = np.percentile(boot, [2.5, 97.5]) if boot else (width, width)
            self._ens_width = cached = (ens, model, width, wflags, lo, hi)
        width, wflags, lo, hi = cached[2:]
        flags.update(wflags)
        return Estimate(width, (float(min(lo, width)), float(max(hi, width))), ens.tti_ad,
                        ens.count, self.n_rejected, self.method, tuple(sorted(flags)),
                        self._impact_peak(), basis=BASIS_ENSEMBLE, **chain)

    def _destress_scale(self) -> float:
        """Give F_c / m_o at the radial load: the de-stress's scale [m/s^2]."""
        if self._scale[0] != self.radial_load:
            central = self.bearing.load_distribution(self.radial_load).central_load
            self._scale = (self.radial_load, central / self.bearing.outer_mass)
        return self._scale[1]

    def _snr(self, ens: EnsembleTiming | None) -> float:
        noise = self._detector.noise
        if not noise:
            return math.nan
        if ens is not None:
            return ens.impact / noise
        tr = self._tracker
        if tr.count >= tr.settings.min_passages:
            # the ensemble's impact depth, averaged once per state of the ensemble (this
            # runs every frame the estimate may have changed)
            if self._ens_depth[0] != tr.total:
                mean = tr.passages().mean(axis=0)
                self._ens_depth = (tr.total, float(-mean[tr.pre - 3:tr.pre + 4].min()))
            return self._ens_depth[1] / noise
        return self._impact_peak() / noise

    def _quiet_periods(self) -> float:
        """Ball-pass periods since the detector last found a passage [1]."""
        if self._quiet_since is None or not self._speed_hz > 0:
            return 0.0
        period = 1.0 / self.bearing.ball_pass_frequency_outer(self._speed_hz)
        return (self._stream_end - self._quiet_since) / period

    def _window_stats(self) -> tuple:
        """
        Give the window's widths and medians, computed once per state of the window.

        :returns: ``(widths [m], median width [m], its interval (low, high) [m], median
            A-to-D time [s], median sharpness [1], 90th percentile A-to-D time [s], the
            newest passages' :func:`flight_ring` [1])``; the node asks every frame, the
            window changes with each passage.
        """
        key = self._window_key()
        if self._stats[0] != key:
            win = self._window
            widths = [p.width for p in win]
            med, lo, hi = median_interval(widths)
            ttis = [p.tti_ad for p in win]
            tti = median_interval(ttis)[0] if widths else math.nan
            tail = float(np.percentile(ttis, 90)) if widths else math.nan
            sharp = [p.sharpness for p in win if math.isfinite(p.sharpness)]
            sharpness = float(np.median(sharp)) if sharp else math.nan
            # the shapes of the window's newest passages (the window may have dropped
            # older ones by time)
            k = min(len(win), len(self._shapes))
            shapes = list(self._shapes)[len(self._shapes) - k:] if k else []
            after_a = max(RING_AFTER_A, RING_DAQ_SAMPLES[0] / self.sample_rate)
            before_d = max(RING_BEFORE_D, RING_DAQ_SAMPLES[1] / self.sample_rate)
            ring = flight_ring(shapes, self._detector.fs, tti, after_a, before_d)
            self._stats = (key, widths, med, lo, hi, tti, sharpness, tail, ring)
        return self._stats[1:]

    def _window_key(self) -> tuple[int, int, int]:
        """Give what changes whenever the window does: passages, load or method, length."""
        return (self._n_found, self._changes, len(self._window))

    def _impact_peak(self) -> float:
        """
        Give the window's median impact peak [m/s^2], once per state of the window.

        Apart from the other statistics: the cross-check asks for it after every frame
        (offline, every block changes the window), the rest only when an estimate is made.
        """
        key = self._window_key()
        if self._peak[0] != key:
            peaks = [-p.peak_d for p in self._window if math.isfinite(p.peak_d)]
            self._peak = (key, median_interval(peaks)[0] if peaks else math.nan)
        return self._peak[1]
