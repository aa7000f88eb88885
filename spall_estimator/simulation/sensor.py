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

"""Streaming anti-aliasing decimator and sensor path (resonance, noise, offset)."""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping

import numpy as np
import numpy.typing as npt
from scipy import signal
from spall_estimator.simulation.chain import Mode, ModeFilter, modes_from_lists


class Decimator:
    """
    Linear-phase FIR decimation of cell-averaged samples, streaming and exactly timed.

    Input sample ``i`` is the mean over ``[i, i+1)`` input periods; output sample
    ``k`` is the filtered signal at time ``k`` output periods, so the filter's delay
    is compensated (the caller supplies input samples ahead of time).

    :param factor: decimation factor (input rate over output rate).
    :param numtaps: FIR length, even (so its delay is a half-integer and the cell
        centres line up with the output instants).
    :param passband: cut-off as a fraction of the output Nyquist frequency.
    """

    def __init__(self, factor: int = 4, numtaps: int = 256, passband: float = 0.9) -> None:
        if factor < 1 or numtaps % 2 or numtaps % factor or numtaps < 2 * factor:
            raise ValueError('need factor >= 1 and an even numtaps, a multiple of factor')
        self.factor = int(factor)
        self.numtaps = int(numtaps)
        if factor == 1:
            self.taps = np.zeros(numtaps)
            self.taps[numtaps // 2] = 1.0
        else:
            self.taps = signal.firwin(numtaps, passband / factor, window=('kaiser', 8.0))
        half = numtaps // 2
        #: input samples needed beyond the last output instant
        self.lookahead = half
        # history: input samples from index (next_out * factor - half) on
        self._buf = np.zeros(half)
        self._next_out = 0

    def needed(self, n_out: int) -> int:
        """
        Input samples still to supply before ``n_out`` more outputs can be produced.

        :param n_out: number of outputs wanted.
        :returns: number of input samples.
        """
        last = (self._next_out + n_out - 1) * self.factor + self.lookahead
        have = self._next_out * self.factor - self.lookahead + len(self._buf)
        return max(0, last + 1 - have)

    def process(self, x: npt.ArrayLike, n_out: int) -> npt.NDArray[np.float64]:
        """
        Append input samples and return ``n_out`` output samples.

        :param x: new input samples, exactly :meth:`needed` of them.
        :param n_out: number of outputs.
        :returns: the outputs.
        """
        self._buf = np.concatenate([self._buf, np.asarray(x, dtype=float)])
        f = self.factor
        span = (n_out - 1) * f + self.numtaps
        seg = self._buf[:span]
        if len(seg) < span:
            raise ValueError(f'need {span - len(seg)} more input samples')
        # polyphase: v[f k] = sum_p sum_i h[f i + p] s[f (k + L - 1 - i) + f - 1 - p], L = N / f
        out = np.zeros(n_out)
        for p in range(f):
            phase = seg[f - 1 - p::f]
            out += np.convolve(phase, self.taps[p::f], mode='valid')[:n_out]
        self._buf = self._buf[n_out * f:]
        self._next_out += n_out
        return out


@dataclass(frozen=True)
class SensorOptions:
    """
    What lies between the outer ring and the data: each off by default.

    :param noise_std: white noise standard deviation at the output rate [m/s^2].
    :param resonance_hz: natural frequency of a single structural resonance between ring
        and sensor [Hz]; 0 for none (the same as one entry of ``modes`` of gain 1).
    :param resonance_damping: its damping ratio [1].
    :param offset: constant offset [m/s^2].
    :param modes: structural modes of housing and mount, in cascade
        (:class:`~spall_estimator.simulation.chain.Mode`).
    :param shaft_harmonics: amplitudes of the shaft speed's 1st, 2nd, ... harmonic [m/s^2].
    :param gear_teeth: teeth of a gear on the shaft [1]; 0 for none.
    :param gear_harmonics: amplitudes of the gear mesh's 1st, 2nd, ... harmonic [m/s^2].
    :param pwm_hz: a motor drive's PWM carrier frequency [Hz]; 0 for none.
    :param pwm_amplitudes: amplitude of the carrier, then of its sidebands at +-2, +-4, ...
        times the electrical frequency [m/s^2].
    :param pole_pairs: the motor's pole pairs (electrical frequency = pole pairs x shaft
        speed) [1].
    :param slip: std of the cage's random speed factor per ball-pass period [1].
    :param speed_drift: relative std of the shaft speed's slow random drift [1].
    :param drift_seconds: correlation time of the drift [s].
    :param warm_shift: relative change of every mode's frequency as the machine warms
        [1] (a mount that softens: negative); 0 for modes that stay put.
    :param warm_seconds: thermal time constant of that change [s]
        (:func:`~spall_estimator.simulation.chain.warmed`).
    """

    noise_std: float = 0.0
    resonance_hz: float = 0.0
    resonance_damping: float = 0.05
    offset: float = 0.0
    modes: tuple[Mode, ...] = ()
    shaft_harmonics: tuple[float, ...] = ()
    gear_teeth: int = 0
    gear_harmonics: tuple[float, ...] = ()
    pwm_hz: float = 0.0
    pwm_amplitudes: tuple[float, ...] = ()
    pole_pairs: int = 2
    slip: float = 0.0
    speed_drift: float = 0.0
    drift_seconds: float = 2.0
    warm_shift: float = 0.0
    warm_seconds: float = 60.0

    def __post_init__(self) -> None:
        """Reject negative or non-finite settings."""
        for name in ('noise_std', 'resonance_hz', 'resonance_damping', 'slip', 'speed_drift',
                     'pwm_hz'):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f'sensor {name} must be a non-negative number, got {value!r}')
        if not math.isfinite(self.offset):
            raise ValueError(f'sensor offset must be finite, got {self.offset!r}')
        if not (math.isfinite(self.drift_seconds) and self.drift_seconds > 0.0):
            raise ValueError(f'sensor drift_seconds must be positive, got {self.drift_seconds!r}')
        if not (math.isfinite(self.warm_shift) and abs(self.warm_shift) <= 0.5):
            raise ValueError('sensor warm_shift must be a relative change within +-0.5, got '
                             f'{self.warm_shift!r}')
        if not (math.isfinite(self.warm_seconds) and self.warm_seconds > 0.0):
            raise ValueError(f'sensor warm_seconds must be positive, got {self.warm_seconds!r}')
        if self.gear_teeth < 0:
            raise ValueError(f'sensor gear_teeth must be non-negative, got {self.gear_teeth!r}')
        if self.pole_pairs < 1:
            raise ValueError(f'sensor pole_pairs must be at least 1, got {self.pole_pairs!r}')
        for name in ('shaft_harmonics', 'gear_harmonics', 'pwm_amplitudes'):
            if not all(math.isfinite(v) for v in getattr(self, name)):
                raise ValueError(f'sensor {name} must be finite amplitudes')
        if self.slip > 0.2 or self.speed_drift > 0.2:
            raise ValueError('sensor slip and speed_drift are fractions of at most 0.2')

    @property
    def all_modes(self) -> tuple[Mode, ...]:
        """``modes`` plus the single ``resonance_hz`` one, if set."""
        extra = (Mode(self.resonance_hz, self.resonance_damping),) if self.resonance_hz else ()
        return extra + tuple(self.modes)


def Resonance(fs: float, natural_hz: float, damping: float) -> ModeFilter:  # noqa: N802
    """
    Base-excitation transmissibility of a single-mode structure, streaming.

    ``H(s) = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2)``: the sensor's acceleration for
    the ring's, discretised with its poles exact (see the ModeFilter).

    :param fs: sample rate [Hz].
    :param natural_hz: natural frequency [Hz], below fs/2.
    :param damping: damping ratio [1], in (0, 1].
    :returns: the filter (a :class:`~spall_estimator.simulation.chain.ModeFilter` of gain 1).
    """
    return ModeFilter(fs, Mode(natural_hz, damping))


def sensor_options(values: Mapping[str, Any]) -> SensorOptions:
    """
    Build the measurement chain from parameters (``noise.std`` and the ``sensor.*`` block).

    :param values: ``{parameter name: value}``; missing keys take the defaults (a flat,
        noise-free sensor).
    :returns: the options.
    :raises ValueError: for lists that do not match or values that are not physical.
    """
    modes = modes_from_lists(values.get('sensor.modes.frequencies', ()),
                             values.get('sensor.modes.dampings', (0.05,)),
                             values.get('sensor.modes.gains', (1.0,)))
    return SensorOptions(
        noise_std=float(values.get('noise.std', 0.0)), modes=modes,
        shaft_harmonics=tuple(float(v) for v in values.get('sensor.shaft_harmonics', ())),
        gear_teeth=int(values.get('sensor.gear.teeth', 0)),
        gear_harmonics=tuple(float(v) for v in values.get('sensor.gear.harmonics', ())),
        pwm_hz=float(values.get('sensor.pwm.carrier', 0.0)),
        pwm_amplitudes=tuple(float(v) for v in values.get('sensor.pwm.amplitudes', ())),
        pole_pairs=int(values.get('sensor.pwm.pole_pairs', 2)),
        slip=float(values.get('sensor.slip', 0.0)),
        speed_drift=float(values.get('sensor.speed_drift', 0.0)),
        drift_seconds=float(values.get('sensor.drift_seconds', 2.0)),
        warm_shift=float(values.get('sensor.modes.warm_shift', 0.0)),
        warm_seconds=float(values.get('sensor.modes.warm_seconds', 60.0)))
