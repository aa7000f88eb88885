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

"""A dependency-free progress bar for long commands (stderr, redrawn only on a terminal)."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """
    Progress of a job measured in simulated seconds.

    On a terminal the bar is redrawn in place at most ten times a second; elsewhere
    (CI, a pipe) one line is printed every 10%.

    :param total: the job's size [s].
    :param label: what is being done.
    :param stream: where to draw (stderr by default).
    :param enabled: draw at all.
    :param unit: unit of the work (``s`` of simulation shows the real-time factor).
    """

    def __init__(self, total: float, label: str, stream: TextIO | None = None,
                 enabled: bool = True, unit: str = 's') -> None:
        self.total = max(float(total), 1e-12)
        self.label = label
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.unit = unit
        self.tty = bool(getattr(self.stream, 'isatty', lambda: False)())
        self._start = time.monotonic()
        self._last_draw = 0.0
        self._last_decile = -1

    def update(self, done: float) -> None:
        """
        Report progress.

        :param done: work done so far [s].
        """
        if not self.enabled:
            return
        frac = min(max(done / self.total, 0.0), 1.0)
        now = time.monotonic()
        elapsed = now - self._start
        if self.tty:
            if now - self._last_draw < 0.1 and frac < 1.0:
                return
            self._last_draw = now
            width = 30
            filled = int(round(width * frac))
            speed = done / elapsed if elapsed > 0 else 0.0
            extra = f' ({speed:.1f}x real time)' if self.unit == 's' else ''
            self.stream.write(f'\r{self.label} [{"#" * filled}{"." * (width - filled)}] '
                              f'{100 * frac:5.1f}% {done:g}/{self.total:g} {self.unit}{extra}')
            if frac >= 1.0:
                self.stream.write('\n')
            self.stream.flush()
            return
        decile = int(frac * 10)
        if decile > self._last_decile:
            self._last_decile = decile
            self.stream.write(f'{self.label}: {100 * frac:.0f}% ({done:g}/{self.total:g} '
                              f'{self.unit}, {elapsed:.1f} s elapsed)\n')
            self.stream.flush()
