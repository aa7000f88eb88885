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
The measurement chain of a real machine, between the outer ring and the data.

- **Structural modes** (housing, mount): a cascade of stages, each
  ``(1 - g) + g T(s)`` with ``T(s) = (2 zeta w s + w^2) / (s^2 + 2 zeta w s + w^2)`` the
  base-excitation transmissibility of a single mode and ``g`` its participation (1: the
  whole signal passes through the mode). They act on the analogue signal, before the
  DAQ's anti-aliasing (the simulator applies them at its oversampled cell rate).
  A mount that warms drifts in frequency: every mode's frequency approaches
  ``f (1 + shift)`` exponentially with a thermal time constant (:func:`warmed`).
- **Machine tones**: harmonics of the shaft speed and of a gear mesh (teeth times the
  shaft speed), phase-continuous through speed changes; and a motor drive's PWM carrier
  (a fixed frequency, the drive's clock) with its sidebands at twice, four times, ... the
  motor's electrical frequency (pole pairs times the shaft speed) on either side.
- **Cage slip**: the cage's speed differs from its kinematic value by a random factor
  that changes every ball-pass period (a standard deviation of ``slip``), so the
  passages are spaced randomly by that fraction of the period; the tachometer does not
  see it.
- **Speed drift**: a slow random (Ornstein-Uhlenbeck) change of the shaft speed, of
  relative standard deviation ``speed_drift`` and correlation time ``drift_seconds``;
  the tachometer (the frames' shaft speed, ``/joint_states``) follows it.
- White noise and an offset, added last.
"""

from __future__ import annotations

import cmath
from dataclasses import dataclass
import math

import numpy as np
import numpy.typing as npt
from scipy import signal


@dataclass(frozen=True)
class Mode:
    """
    One structural mode of the chain.

    :param frequency: natural frequency [Hz].
    :param damping: damping ratio [1], in (0, 1].
    :param gain: participation [1], in (0, 1]: the share of the signal that passes
        through the mode.
    """

    frequency: float
    damping: float = 0.05
    gain: float = 1.0

    def __post_init__(self) -> None:
        """Reject a mode that is not physical."""
        if not (math.isfinite(self.frequency) and self.frequency > 0.0):
            raise ValueError(f'mode frequency must be a positive number of Hz, got '
                             f'{self.frequency!r}')
        if not (math.isfinite(self.damping) and 0.0 < self.damping <= 1.0):
            raise ValueError(f'mode damping ratio must lie in (0, 1], got {self.damping!r}')
        if not (math.isfinite(self.gain) and 0.0 < self.gain <= 1.0):
            raise ValueError(f'mode gain must lie in (0, 1], got {self.gain!r}')


def warmed(mode: Mode, shift: float, warm_seconds: float, t: float) -> Mode:
    """
    Give a mode as the machine warms: its frequency ``f (1 + shift (1 - exp(-t / tau)))``.

    A housing or mount softens (or stiffens) with temperature; the frequency approaches
    its warm value exponentially with the thermal time constant ``tau``.

    :param mode: the mode when cold.
    :param shift: relative change of its frequency once warm [1] (negative: softer).
    :param warm_seconds: thermal time constant ``tau`` [s].
    :param t: stream time [s].
    :returns: the mode at ``t``.
    """
    factor = 1.0 + shift * (1.0 - math.exp(-max(t, 0.0) / warm_seconds))
    return Mode(mode.frequency * factor, mode.damping, mode.gain)


def modes_from_lists(frequencies, dampings, gains) -> tuple[Mode, ...]:
    """
    Modes from parallel lists, as the parameters give them.

    :param frequencies: natural frequencies [Hz]; a 0 stands for no mode (a parameter
        cannot be an empty list).
    :param dampings: damping ratios [1]: one per mode, or a single one for all.
    :param gains: participations [1]: one per mode, a single one for all, or none (1).
    :returns: the modes.
    :raises ValueError: if the lists do not match.
    """
    f = [float(v) for v in frequencies]
    d = [float(v) for v in dampings] or [0.05]
    g = [float(v) for v in gains] or [1.0]
    for name, values in (('damping', d), ('gain', g)):
        if len(values) not in (1, len(f)):
            raise ValueError(f'sensor.modes: {len(values)} {name} values for {len(f)} '
                             'frequencies (give one per mode, or one for all)')
    return tuple(Mode(fi, d[i if len(d) > 1 else 0], g[i if len(g) > 1 else 0])
                 for i, fi in enumerate(f) if fi != 0.0)


class ModeFilter:
    """
    One mode's stage ``(1 - g) + g T(z)``, streaming, its poles those of the analogue mode.

    The digital poles are the analogue ones sampled, ``exp(s / fs)``: the mode's frequency
    and damping ratio exactly, whatever the rate. The numerator gives the stage the
    analogue stage's response at zero frequency (1) and at the mode's natural frequency
    (``1 - j g / (2 zeta)``), magnitude and phase. Where the stage's response counts (over
    0.3 of its peak, up to 0.45 of the rate) it is within 2.6 dB of the analogue one at
    51.2 kHz for modes up to 20 kHz of damping up to 0.2 (6.3 dB near the Nyquist frequency
    for a 12 kHz mode of damping 0.2 through which 0.7 of the signal passes, where the
    bilinear transform erred as much), within 0.2 dB at the simulator's cell rates (about
    200 kHz). A bilinear transform prewarped at the mode, as before, kept the peak but
    narrowed the mode near the Nyquist frequency: damping 0.02 came out 0.0094 at 8 kHz
    and 0.0013 at 12 kHz sampled at 25.6 kHz, 0.0052 at 20 kHz at 51.2 kHz, its response
    up to 24 dB off between DC and the peak (BENCHMARKS.md, issue 12).

    :param fs: rate it acts at [Hz].
    :param mode: the mode; its frequency below fs/2.
    """

    def __init__(self, fs: float, mode: Mode) -> None:
        self.fs = float(fs)
        self._zi = np.zeros(2)
        self.retune(mode)

    def retune(self, mode: Mode) -> None:
        """
        Give the stage a new mode from the next sample on, keeping its state.

        A mount whose frequency drifts (it warms) is followed block by block; the state
        carries the ring across the change.

        :param mode: the mode; its frequency below fs/2.
        :raises ValueError: for a frequency not below fs/2.
        """
        fs = self.fs
        if not 0.0 < mode.frequency < fs / 2.0:
            raise ValueError(f'mode {mode.frequency:g} Hz must lie in (0, {fs / 2:g} Hz)')
        w = 2.0 * math.pi * mode.frequency
        z = mode.damping
        pole = cmath.exp(w * complex(-z, math.sqrt(1.0 - z * z)) / fs)
        a = np.array([1.0, -2.0 * pole.real, abs(pole) ** 2])
        # b0 + b1 e^-jt + b2 e^-2jt = A(e^jt) H at t = w / fs, and sum(b) = sum(a) at DC
        t = w / fs
        k = np.arange(3)
        target = complex(a @ np.exp(-1j * t * k)) * complex(1.0, -mode.gain / (2.0 * z))
        system = np.array([np.ones(3), np.cos(t * k), -np.sin(t * k)])
        self.b = np.linalg.solve(system, [a.sum(), target.real, target.imag])
        self.a = a

    def process(self, x: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """
        Filter the next block.

        :param x: input acceleration [m/s^2].
        :returns: output acceleration [m/s^2].
        """
        y, self._zi = signal.lfilter(self.b, self.a, np.asarray(x, dtype=float), zi=self._zi)
        return y


def through_modes(x: npt.ArrayLike, fs: float, modes: tuple[Mode, ...] | list[Mode],
                  oversample: int = 4) -> npt.NDArray[np.float64]:
    """
    Pass a sampled, band-limited signal through analogue modes.

    The modes act at ``oversample`` times the rate (polyphase interpolation and
    decimation, zero phase, flat to 0.42 of the rate), as the simulator applies them at
    its cell rate: sampled at the signal's own rate, a digital stage matches the mode
    at zero frequency and at the mode only, and near the Nyquist frequency it may be
    several dB off (above a low, broad mode). Modes up to ``oversample / 2`` times the
    rate are applied (a mode above the Nyquist frequency still shapes the band below).

    :param x: acceleration [m/s^2], sampled at ``fs``.
    :param fs: its rate [Hz].
    :param modes: the modes, in order.
    :param oversample: factor of the rate the modes act at [1].
    :returns: the acceleration through the modes [m/s^2], as many samples as ``x``.
    """
    x = np.asarray(x, dtype=np.float64)
    fine = [m for m in modes if m.frequency < 0.5 * oversample * fs]
    if not fine:
        return x.copy()
    y = signal.resample_poly(x, oversample, 1)
    for mode in fine:
        y = ModeFilter(oversample * fs, mode).process(y)
    return signal.resample_poly(y, 1, oversample)[:x.size]


class Tones:
    """
    Shaft, gear-mesh and PWM tones, phase-continuous when the speed changes.

    :param shaft_amplitudes: amplitude of the shaft's 1st, 2nd, ... harmonic [m/s^2].
    :param gear_teeth: teeth of the gear on the shaft (mesh frequency = teeth x shaft
        speed) [1]; 0 for no gear.
    :param gear_amplitudes: amplitude of the mesh's 1st, 2nd, ... harmonic [m/s^2].
    :param pwm_hz: a motor drive's PWM carrier frequency [Hz]; 0 for none.
    :param pwm_amplitudes: amplitude of the carrier, then of each of its sidebands at
        ``+-2 k`` times the electrical frequency, k = 1, 2, ... [m/s^2].
    :param pole_pairs: the motor's pole pairs (electrical frequency = pole pairs x shaft
        speed) [1].
    """

    def __init__(self, shaft_amplitudes=(), gear_teeth: int = 0, gear_amplitudes=(),
                 pwm_hz: float = 0.0, pwm_amplitudes=(), pole_pairs: int = 2) -> None:
        orders = [(k + 1.0, a) for k, a in enumerate(shaft_amplitudes) if a]
        if gear_teeth > 0:
            orders += [(gear_teeth * (k + 1.0), a) for k, a in enumerate(gear_amplitudes) if a]
        self.orders = np.array([o for o, _ in orders])
        self.amplitudes = np.array([a for _, a in orders])
        # fixed, distinct starting phases (deterministic)
        self._phase0 = 2.0 * math.pi * ((np.arange(self.orders.size) * 0.618034) % 1.0)
        self._rev = 0.0  # shaft angle [rev]
        # the PWM lines: (shaft orders of their offset from the carrier, amplitude)
        pwm = [(0.0, pwm_amplitudes[0])] if pwm_hz > 0.0 and len(pwm_amplitudes) else []
        for k, a in enumerate(tuple(pwm_amplitudes)[1:] if pwm else (), start=1):
            pwm += [(2.0 * k * pole_pairs, a), (-2.0 * k * pole_pairs, a)]
        self.pwm_hz = float(pwm_hz)
        self._pwm = np.array([o for o, a in pwm if a])
        self._pwm_amplitudes = np.array([a for _, a in pwm if a])
        self._pwm_phase0 = 2.0 * math.pi * ((np.arange(self._pwm.size) * 0.381966) % 1.0)
        self._t = 0.0    # stream time [s]

    @property
    def active(self) -> bool:
        """Whether any tone is configured [bool]."""
        return bool(self.orders.size or self._pwm.size)

    def process(self, n: int, fs: float, shaft_hz: float) -> npt.NDArray[np.float64]:
        """
        Compute the next ``n`` samples of the tones.

        :param n: samples.
        :param fs: sample rate [Hz].
        :param shaft_hz: shaft speed during them [Hz].
        :returns: acceleration [m/s^2]; tones above 0.45 fs, which a DAQ's anti-aliasing
            filter removes, are left out.
        """
        rev = self._rev + shaft_hz / fs * np.arange(n)
        t = self._t + np.arange(n) / fs
        self._rev += shaft_hz / fs * n
        self._t += n / fs
        ang = 2.0 * math.pi * np.outer(rev, self.orders) + self._phase0
        passed = np.where(self.orders * shaft_hz < 0.45 * fs, self.amplitudes, 0.0)
        out = np.sin(ang) @ passed
        if self._pwm.size:
            # the carrier at the drive's clock, each sideband's offset at the shaft's angle
            ang = 2.0 * math.pi * (self.pwm_hz * t[:, None] + np.outer(rev, self._pwm)) \
                + self._pwm_phase0
            freqs = self.pwm_hz + self._pwm * shaft_hz
            passed = np.where((freqs > 0.0) & (freqs < 0.45 * fs), self._pwm_amplitudes, 0.0)
            out = out + np.cos(ang) @ passed
        return out


class SpeedSchedule:
    """
    The cage's slip and the shaft's drift, as speed factors over stream time.

    :param ball_pass_hz: ball-pass frequency of the outer race at the nominal speed [Hz].
    :param slip: std of the cage speed's random factor per ball-pass period [1].
    :param speed_drift: relative std of the shaft speed's slow drift [1].
    :param drift_seconds: correlation time of the drift [s].
    :param seed: seed of its random numbers.
    """

    def __init__(self, ball_pass_hz: float, slip: float = 0.0, speed_drift: float = 0.0,
                 drift_seconds: float = 2.0, seed: int = 0) -> None:
        self.period = 1.0 / ball_pass_hz
        self.slip = float(slip)
        self.speed_drift = float(speed_drift)
        self.drift_seconds = float(drift_seconds)
        self._rng = np.random.default_rng([seed, 0x51])
        self._drift = 0.0
        self._slip_factor = 1.0
        self._next_boundary = 0.0

    @property
    def active(self) -> bool:
        """Whether the speed varies at all [bool]."""
        return self.slip > 0.0 or self.speed_drift > 0.0

    def next_change(self, t: float) -> float:
        """
        Stream time of the next change of the factors after ``t`` [s].

        :param t: now [s].
        :returns: the time [s].
        """
        return self._next_boundary if self._next_boundary > t else t + self.period

    def advance(self, t: float) -> tuple[float, float]:
        """
        Give the factors from time ``t`` on, drawing new ones at a period boundary.

        :param t: now [s].
        :returns: ``(shaft factor, cage factor)`` [1]: the shaft speed is the nominal
            one times the first; the cage turns at the shaft's kinematic cage speed
            times the second.
        """
        if t >= self._next_boundary - 1e-12:
            if self.speed_drift > 0.0:
                # exact Ornstein-Uhlenbeck update over one period
                r = math.exp(-self.period / self.drift_seconds)
                self._drift = r * self._drift + self.speed_drift * math.sqrt(1.0 - r * r) \
                    * float(self._rng.normal())
            if self.slip > 0.0:
                self._slip_factor = 1.0 + self.slip * float(self._rng.normal())
            self._next_boundary = (math.floor(t / self.period + 1e-9) + 1.0) * self.period
        return 1.0 + self._drift, self._slip_factor
