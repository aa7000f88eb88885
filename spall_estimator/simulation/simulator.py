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
Streaming bearing simulator: outer-ring vertical acceleration as consecutive frames.

Either model (``general``, the multi-body model of Sect. 3, or ``reduced``,
the Sect. 2.3 response driven by the closed-form trajectory) produces the
ring's acceleration averaged over cells at ``oversample`` times the output
rate; an optional structural resonance acts at that rate; a linear-phase FIR
decimates to the output rate with its delay compensated, so output sample
``k`` is the signal at time ``k / sample_rate``; noise and offset are added
last. Memory is constant for any duration and a run is deterministic for a
given seed.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Iterator

import numpy as np
import numpy.typing as npt

from spall_estimator.physics import closed_form as cf
from spall_estimator.physics.bearing import Bearing
from spall_estimator.physics.general_model import GeneralModel, ModelEvent
from spall_estimator.physics.reduced_model import passage, ReducedPassage
from spall_estimator.simulation.chain import ModeFilter, SpeedSchedule, Tones, warmed
from spall_estimator.simulation.sensor import Decimator, SensorOptions

MODELS: tuple[str, ...] = ('general', 'reduced')
#: the longest coarse step of the general model [s]: one step a cell at 51200 Hz x 4 cells,
#: where the model was shown converged (halving it moves A-D by 0.001%)
MAX_CELL_STEP = 1.0 / 204800.0
#: output samples between two retunings of a mount that warms (20 ms at 51.2 kHz)
WARM_BLOCK = 1024


@dataclass(frozen=True)
class Frame:
    """
    One block of consecutive samples.

    :param seq: frame counter, from 0.
    :param t0: time of the first sample [s].
    :param sample_rate: [Hz].
    :param samples: outer ring vertical acceleration, positive up [m/s^2].
    :param shaft_hz: shaft speed during the frame [Hz].
    """

    seq: int
    t0: float
    sample_rate: float
    samples: npt.NDArray[np.float64]
    shaft_hz: float


class _ReducedStream:
    """
    Superposes reduced-model passages, one per ball pass, on a cell grid.

    The passage response is computed once per operating point with a step of
    ``cell_dt / steps_per_cell``; each passage starts on that step grid (a
    timing error of at most half a step, 0.15 µs by default).
    """

    steps_per_cell = 16

    def __init__(self, bearing: Bearing, shaft_hz: float, radial_load: float, width: float,
                 cell_dt: float, first_entry: float) -> None:
        self.bearing = bearing
        self.cell_dt = cell_dt
        self.cells = 0
        self._passages: list[tuple[int, npt.NDArray[np.float64]]] = []
        q = self.steps_per_cell
        self._next = int(round(first_entry / cell_dt * q))  # in template steps
        self.configure(shaft_hz, radial_load, width)

    def configure(self, shaft_hz: float, radial_load: float, width: float) -> None:
        self.shaft_hz, self.radial_load, self.width = shaft_hz, radial_load, width
        self.period = 1.0 / self.bearing.ball_pass_frequency_outer(shaft_hz)
        self._template = None
        lb = cf.lower_bound(self.bearing, shaft_hz, radial_load)
        if width > lb:
            # the inner ring rings for several ball passes: keep six periods of response
            q = self.steps_per_cell
            resp: ReducedPassage = passage(self.bearing, shaft_hz, radial_load, width,
                                           duration=6.0 * self.period, dt=self.cell_dt / q)
            self.last_passage = resp
            n_c = len(resp.velocity) // q
            # by sub-cell phase, contiguous: phases[r, c] = velocity at step c q + r
            self._template = np.ascontiguousarray(
                resp.velocity[:n_c * q].reshape(n_c, q).T)
        self._period_steps = self.period / self.cell_dt * self.steps_per_cell
        self._phase = float(self._next)

    @property
    def time(self) -> float:
        return self.cells * self.cell_dt

    def set_spacing(self, shaft_hz: float) -> None:
        """Space the next passages as at ``shaft_hz`` (their shape stays the configured one)."""
        self._period_steps = (self.steps_per_cell / self.cell_dt
                              / self.bearing.ball_pass_frequency_outer(shaft_hz))

    def run(self, n_cells: int) -> npt.NDArray[np.float64]:
        q = self.steps_per_cell
        first = self.cells * q                    # template-step index of the first edge
        last = (self.cells + n_cells) * q         # ... and of the last edge
        while self._template is not None and self._next <= last:
            self._passages.append((self._next, self._template))
            self._phase += self._period_steps
            self._next = int(round(self._phase))
        if self._template is None:
            self._next = max(self._next, last + 1)
            self._phase = float(self._next)
        vel = np.zeros(n_cells + 1)
        keep = []
        for start, phases in self._passages:
            n_tpl = phases.shape[1] * q
            # edges e = 0..n_cells sit at step first + e q; passage step = that - start
            e_lo = -((first - start) // q) if start > first else 0
            e_hi = min(n_cells, (start + n_tpl - 1 - first) // q)
            if e_hi >= e_lo:
                i0 = first + e_lo * q - start
                row, c0 = i0 % q, i0 // q
                vel[e_lo:e_hi + 1] += phases[row, c0:c0 + e_hi - e_lo + 1]
            if start + n_tpl - 1 > last:
                keep.append((start, phases))
        self._passages = keep
        self.cells += n_cells
        return np.diff(vel) / self.cell_dt


class BearingSimulator:
    """
    Simulated outer-ring accelerometer of a bearing with an outer-race spall.

    :param bearing: the bearing.
    :param width: spall width [m]; 0 for a healthy bearing.
    :param shaft_hz: shaft speed [Hz].
    :param radial_load: radial load [N].
    :param model: ``general`` or ``reduced``.
    :param sample_rate: output rate [Hz].
    :param sensor: noise, resonance and offset.
    :param seed: seed of the noise generator.
    :param oversample: cells per output sample (the anti-aliasing stage's rate).
    :param n_sub: general model: steps per cell near the spall and during impacts.
    :param n_coarse: general model: steps per cell elsewhere.
    """

    def __init__(self, bearing: Bearing, width: float, shaft_hz: float, radial_load: float,
                 model: str = 'general', sample_rate: float = 51200.0,
                 sensor: SensorOptions | None = None, seed: int = 0, oversample: int = 4,
                 n_sub: int = 8, n_coarse: int = 1) -> None:
        if model not in MODELS:
            raise ValueError(f"unknown model {model!r}: use one of {', '.join(MODELS)}")
        if not (sample_rate > 0.0 and math.isfinite(sample_rate)):
            raise ValueError(f'sample rate must be a positive number of Hz, got {sample_rate!r}')
        if not (shaft_hz > 0.0 and math.isfinite(shaft_hz)):
            raise ValueError(f'shaft speed must be a positive number of Hz, got {shaft_hz!r}')
        self.bearing = bearing
        self.model_name = model
        self.sample_rate = float(sample_rate)
        self.sensor = sensor or SensorOptions()
        self.oversample = int(oversample)
        cell_dt = 1.0 / (self.sample_rate * self.oversample)
        self.cell_dt = cell_dt
        self.shaft_hz = float(shaft_hz)
        self.radial_load = float(radial_load)
        self.width = float(width)
        if model == 'general':
            # the steps never exceed those validated at 51200 Hz x 4 cells (issue 3): a lower
            # output rate takes more steps per cell (at 25600 Hz the heavy rings' contacts
            # are unstable with one step a cell)
            more = max(1, math.ceil(cell_dt / MAX_CELL_STEP - 1e-9))
            self._model: GeneralModel | _ReducedStream = GeneralModel(
                bearing, shaft_hz, radial_load, width, cell_dt=cell_dt, n_sub=n_sub * more,
                n_coarse=n_coarse * more)
        else:
            alpha = math.asin(min(width / (2.0 * bearing.outer_raceway_radius), 1.0))
            first = (math.pi / bearing.n_balls - alpha) / bearing.cage_speed(shaft_hz)
            self._model = _ReducedStream(bearing, shaft_hz, radial_load, width, cell_dt,
                                         first)
        self._decimator = Decimator(self.oversample)
        self._modes = [ModeFilter(self.sample_rate * self.oversample, m)
                       for m in self.sensor.all_modes]
        sens = self.sensor
        for m in sens.all_modes:
            # a mount that warms must stay below the cell rate's Nyquist frequency once warm
            warm = m.frequency * (1.0 + sens.warm_shift)
            if not warm < self.sample_rate * self.oversample / 2.0:
                raise ValueError(f'mode {m.frequency:g} Hz reaches {warm:g} Hz once warm, over '
                                 f'{self.sample_rate * self.oversample / 2.0:g} Hz')
        self._tones = Tones(sens.shaft_harmonics, sens.gear_teeth, sens.gear_harmonics,
                            sens.pwm_hz, sens.pwm_amplitudes, sens.pole_pairs)
        self._schedule = SpeedSchedule(bearing.ball_pass_frequency_outer(shaft_hz), sens.slip,
                                       sens.speed_drift, sens.drift_seconds, seed)
        #: the speed a tachometer on the shaft reads now [Hz] (the drift, not the slip)
        self.tacho_hz = self.shaft_hz
        self._rng = np.random.default_rng(seed)
        self.samples_out = 0
        self._seq = 0
        #: growth of the spall width [m/s]: the width grows from frame to frame
        self.growth_rate = 0.0
        self._growth_from = (0.0, self.width)   # (time [s], width [m]) growth starts from

    @property
    def time(self) -> float:
        """Time of the next output sample [s]."""
        return self.samples_out / self.sample_rate

    def set_operating_point(self, shaft_hz: float | None = None,
                            radial_load: float | None = None,
                            width: float | None = None) -> None:
        """
        Change speed, load or spall width; effective from the next block.

        :param shaft_hz: shaft speed [Hz].
        :param radial_load: radial load [N].
        :param width: spall width [m].
        """
        if shaft_hz is not None:
            self.shaft_hz = self.tacho_hz = float(shaft_hz)
        if radial_load is not None:
            self.radial_load = float(radial_load)
        if width is not None:
            self.width = float(width)
            self._growth_from = (self.time, self.width)
        if isinstance(self._model, GeneralModel):
            self._model.set_operating_point(self.shaft_hz, self.radial_load)
            if width is not None:
                self._model.set_width(self.width)
        else:
            self._model.configure(self.shaft_hz, self.radial_load, self.width)

    def set_growth(self, rate: float) -> None:
        """
        Let the spall grow at a constant rate from now on (a linear growth).

        The width is updated at every frame of :meth:`frames` to ``w + rate (t - t_now)``.

        :param rate: growth rate [m/s], 0 for none.
        :raises ValueError: for a negative or non-finite rate.
        """
        if not (math.isfinite(rate) and rate >= 0.0):
            raise ValueError(f'growth rate must be 0 or more m/s, got {rate!r}')
        self.growth_rate = float(rate)
        self._growth_from = (self.time, self.width)

    def _grow(self) -> None:
        """Set the width the growth has reached by now."""
        t, w = self._growth_from
        self.width = w + self.growth_rate * (self.time - t)
        if isinstance(self._model, GeneralModel):
            self._model.set_width(self.width)
        else:
            self._model.configure(self.shaft_hz, self.radial_load, self.width)

    def read(self, n: int) -> npt.NDArray[np.float64]:
        """
        Simulate the next ``n`` output samples.

        :param n: number of samples.
        :returns: outer ring vertical acceleration, positive up [m/s^2].
        """
        n = int(n)
        if n <= 0:
            return np.zeros(0)
        if not self._schedule.active:
            out = self._chain(n, self.time)
        else:
            # the speed factors change at ball-pass period boundaries
            parts = []
            done = 0
            while done < n:
                t = (self.samples_out + done) / self.sample_rate
                shaft, cage = self._schedule.advance(t)
                upto = self._schedule.next_change(t)
                m = min(n - done, max(1, math.ceil((upto - t) * self.sample_rate - 1e-9)))
                self.tacho_hz = self.shaft_hz * shaft
                self._set_model_speed(self.tacho_hz * cage)
                parts.append(self._chain(m, t))
                done += m
            out = np.concatenate(parts)
        if self.sensor.noise_std > 0.0:
            out += self._rng.normal(0.0, self.sensor.noise_std, n)
        if self.sensor.offset:
            out += self.sensor.offset
        self.samples_out += n
        return out

    def _chain(self, n: int, t: float) -> npt.NDArray[np.float64]:
        """Make the next ``n`` samples from stream time ``t`` [s] on: model, modes, ..."""
        sens = self.sensor
        if sens.warm_shift and self._modes and n > WARM_BLOCK:
            # a mount that warms: its modes retuned every WARM_BLOCK samples
            parts = [self._chain(min(WARM_BLOCK, n - k), t + k / self.sample_rate)
                     for k in range(0, n, WARM_BLOCK)]
            return np.concatenate(parts)
        if sens.warm_shift:
            for stage, mode in zip(self._modes, sens.all_modes):
                stage.retune(warmed(mode, sens.warm_shift, sens.warm_seconds, t))
        cells = self._model.run(self._decimator.needed(n))
        for mode in self._modes:
            cells = mode.process(cells)
        out = self._decimator.process(cells, n)
        if self._tones.active:
            out += self._tones.process(n, self.sample_rate, self.tacho_hz)
        return out

    def _set_model_speed(self, hz: float) -> None:
        if isinstance(self._model, GeneralModel):
            self._model.set_operating_point(shaft_hz=hz)
        else:
            self._model.set_spacing(hz)

    def frames(self, frame_size: int, n_frames: int | None = None) -> Iterator[Frame]:
        """
        Yield consecutive frames.

        :param frame_size: samples per frame.
        :param n_frames: number of frames; endless if ``None``.
        :returns: a generator of :class:`Frame`.
        """
        if int(frame_size) < 1:
            raise ValueError(f'frame size must be at least 1 sample, got {frame_size!r}')
        count = 0
        while n_frames is None or count < n_frames:
            t0 = self.time
            if self.growth_rate:
                self._grow()
            data = self.read(frame_size)
            yield Frame(self._seq, t0, self.sample_rate, data, self.tacho_hz)
            self._seq += 1
            count += 1

    def drain_events(self) -> list[ModelEvent]:
        """
        Events logged by the general model since the last call (none for ``reduced``).

        :returns: events with simulation times [s].
        """
        if isinstance(self._model, GeneralModel):
            return self._model.drain_events()
        return []

    @property
    def fine_fraction(self) -> float:
        """General model: share of cells stepped finely [1]."""
        return self._model.fine_fraction if isinstance(self._model, GeneralModel) else 0.0
