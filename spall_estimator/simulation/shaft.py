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

"""Shaft joint-state samples at a fixed rate of stream time (for bags and the simulator node)."""

from __future__ import annotations

import math


class ShaftSchedule:
    """
    When to report the shaft, and its angle then.

    :param rate_hz: samples per second of stream time [Hz].
    """

    def __init__(self, rate_hz: float = 20.0) -> None:
        self.period = 1.0 / rate_hz
        self._next = 0.0
        self._angle = 0.0

    def due(self, until: float, shaft_hz: float) -> list[tuple[float, float]]:
        """
        List the samples due up to a stream time, the angle integrated at the given speed.

        :param until: stream time reached [s].
        :param shaft_hz: shaft speed since the previous sample [Hz].
        :returns: ``[(stream time [s], shaft angle in [0, 2π) [rad]), ...]``.
        """
        out = []
        while self._next <= until:
            out.append((self._next, self._angle))
            self._angle = math.fmod(self._angle + 2.0 * math.pi * shaft_hz * self.period,
                                    2.0 * math.pi)
            self._next += self.period
        return out
