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
Estimate the spall width from a bag or a recording.

Reads the ``/accel`` frames of a bag (and the shaft speed from ``/joint_states``
when the bag has it, else ``--shaft-hz`` or the config), or one channel of a
recording (``--input``: WAV, CSV, NPY, MAT; see ``import``), runs the same
streaming core the estimator node runs, and prints a summary, or with ``--json``
one object.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from spall_estimator.cli.common import add_config_argument, add_input_arguments
from spall_estimator.cli.common import open_stream, operating_point, positive_float
from spall_estimator.detection.detector import DetectorSettings
from spall_estimator.detection.ensemble import EnsembleSettings
from spall_estimator.detection.equaliser import EqualiserSettings
from spall_estimator.errors import BagError, ConfigError
from spall_estimator.estimation.estimator import DEFAULT_METHOD, ESTIMATOR_METHODS
from spall_estimator.estimation.estimator import SpallEstimator
from spall_estimator.estimation.trend import growth_trend
from spall_estimator.parameters import ESTIMATOR_DEFAULTS
from spall_estimator.transport import bags
from spall_estimator.transport import frames as ff

#: frames are joined into blocks of about this many samples for speed (same results)
BLOCK = 32768


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """
    Add the subcommand's arguments.

    :param parser: the subcommand's parser.
    """
    add_input_arguments(parser)
    add_config_argument(parser)
    parser.add_argument('--topic', default=bags.ACCEL_TOPIC, help='acceleration topic')
    parser.add_argument('--method', choices=ESTIMATOR_METHODS, default=DEFAULT_METHOD,
                        help=f'width method (default {DEFAULT_METHOD})')
    parser.add_argument('--window', type=int, default=0, metavar='N',
                        help='passages in the window (default: all of the bag)')
    parser.add_argument('--window-seconds', type=float, default=0.0, metavar='S',
                        help='also drop passages older than S seconds before the newest '
                        '(default 0: no time limit)')
    default = DetectorSettings.impact_sharpness
    parser.add_argument('--impact-sharpness', type=float, default=default, metavar='R',
                        help=f'least sharpness of an impact, 0-1 (default {default:g}; '
                        '0.55 for a sensor resonating at 6-8 kHz)')
    parser.add_argument('--no-equalise', action='store_true',
                        help="do not undo the measurement chain's resonances (housing, mount) "
                        'by the blind modal equaliser before timing A and D')
    parser.add_argument('--no-ensemble', action='store_true',
                        help='do not fall back to the ensemble of aligned passages where '
                        'single passages drown in noise')
    parser.add_argument('--error-width', type=positive_float,
                        default=ESTIMATOR_DEFAULTS['health.error_width'], metavar='M',
                        help='width whose time of arrival the growth trend projects [m] '
                        f"(default {ESTIMATOR_DEFAULTS['health.error_width']:g}, as the node)")
    parser.add_argument('--json', action='store_true', help='print one JSON object')


class _Feeder:
    """Joins consecutive frames of one speed into blocks and feeds the estimator."""

    def __init__(self, est: SpallEstimator) -> None:
        self.est = est
        self.parts: list[np.ndarray] = []
        self.t0 = 0.0
        self.speed: float | None = None
        self.next_seq: int | None = None
        self.next_t = 0.0
        self.n = 0
        self.gaps = 0

    def frame(self, frame: ff.AccelFrame, speed: float | None) -> None:
        contiguous = (self.next_seq is not None and frame.seq == self.next_seq
                      and abs(frame.t0 - self.next_t) < 0.5 / frame.sample_rate)
        if self.next_seq is not None and not contiguous:
            self.gaps += 1
        if self.parts and (not contiguous or speed != self.speed or self.n >= BLOCK):
            self.flush()
        if not contiguous:
            self.est.reset_stream()
        if not self.parts:
            self.t0 = frame.t0
            self.speed = speed
        self.parts.append(frame.samples)
        self.n += frame.samples.size
        self.next_seq = frame.seq + 1
        self.next_t = frame.t0 + frame.samples.size / frame.sample_rate

    def flush(self) -> None:
        if self.parts:
            self.est.process(np.concatenate(self.parts), self.t0, self.speed)
        self.parts, self.n = [], 0


def run(args: argparse.Namespace) -> int:
    """
    Run the subcommand.

    :param args: parsed arguments.
    :returns: the exit code.
    """
    sharpness = args.impact_sharpness
    if not 0.0 <= sharpness <= 1.0:
        raise ConfigError(f'--impact-sharpness must lie in [0, 1], got {sharpness:g}')
    if not (args.window_seconds >= 0.0 and math.isfinite(args.window_seconds)):
        raise ConfigError(f'--window-seconds must be 0 or more, got {args.window_seconds:g}')
    config, default_hz, load = operating_point(args)
    reader, label = open_stream(args, args.topic)
    fixed_speed = args.shaft_hz
    speed = None if fixed_speed is None else fixed_speed
    est = None
    feeder = None
    frames = bad = 0
    rate = None
    speed_source = 'argument' if fixed_speed is not None else None
    for item in reader.items():
        if isinstance(item, bags.SpeedSample):
            if fixed_speed is None:
                speed = item.shaft_hz
                speed_source = getattr(reader, 'speed_source', bags.SPEED_TOPIC)
            continue
        if isinstance(item, bags.BadFrame):
            bad += 1
            continue
        if est is None:
            rate = item.sample_rate
            window = args.window if args.window > 0 else 10 ** 7
            est = SpallEstimator(config.bearing, rate, load, method=args.method,
                                 window_passes=window, window_seconds=args.window_seconds,
                                 settings=DetectorSettings(impact_sharpness=sharpness),
                                 equaliser=EqualiserSettings(enabled=not args.no_equalise),
                                 ensemble=EnsembleSettings(enabled=not args.no_ensemble))
            feeder = _Feeder(est)
        if item.sample_rate != rate:
            bad += 1
            continue
        if speed is None and fixed_speed is None and speed_source is None:
            speed, speed_source = default_hz, 'config'
        feeder.frame(item, speed)
        frames += 1
    if est is None:
        raise BagError(f'{label} holds no valid frame on {args.topic}'
                       + (f' ({bad} malformed)' if bad else ''))
    feeder.flush()
    e = est.estimate()
    passes = est.passes
    # the growth over the passages themselves (independent, unlike overlapping windows)
    trend = growth_trend([p.t_d for p in passes], [p.width for p in passes], args.error_width)
    result = {
        'width_m': _num(e.width), 'width_ci_m': [_num(e.ci[0]), _num(e.ci[1])],
        'tti_s': _num(e.tti_ad), 'n_passes': e.n_passes, 'n_rejected': e.n_rejected,
        'method': e.method, 'flags': list(e.flags), 'shaft_hz': speed,
        'speed_source': speed_source, 'load_n': load, 'sample_rate_hz': rate,
        'n_frames': frames, 'n_bad_frames': bad, 'n_gaps': feeder.gaps,
        'damage': reader.damage, 'truth': reader.truth, 'source': reader.source,
        'chain_modes_hz': [m.frequency for m in e.chain_modes],
        'chain_ringing_hz': [m.frequency for m in e.chain_ringing],
        'machine_tones_hz': list(e.chain_tones),
        'impact_sharpness': _num(e.sharpness), 'flight_ring': _num(e.flight_ring),
        'snr': _num(e.snr), 'ball_pass_line_db': _num(e.line_db),
        'ball_pass_line_amplitude_m_s2': _num(e.line_amplitude), 'basis': e.basis,
        'growth_rate_m_s': _num(trend.rate),
        'growth_rate_ci_m_s': [_num(trend.ci[0]), _num(trend.ci[1])],
        'time_to_error_s': _num(trend.time_to_error), 'error_width_m': args.error_width,
        'passes': [{'t_a': p.t_a, 't_d': p.t_d, 'tti_s': p.tti_ad, 'width_m': p.width,
                    'flags': list(p.flags)} for p in passes],
    }
    if args.json:
        print(json.dumps(result))
    else:
        _summary(label, result)
    return 0


def args_error(r: dict) -> str:
    """Give the error width of a result in mm, as text."""
    return f'{r["error_width_m"] * 1e3:g}'


def _num(x: float | None) -> float | None:
    return None if x is None or not math.isfinite(x) else float(x)


def _summary(label: str, r: dict) -> None:
    print(f'{label}: {r["n_frames"]} frames at {r["sample_rate_hz"]:g} Hz, '
          f'shaft {r["shaft_hz"]:g} Hz ({r["speed_source"]}), load {r["load_n"]:g} N')
    src = r.get('source')
    if src:
        print(f'  from {src["file"]} ({src["format"]}), channel {src["channel"]}, scale '
              f'{src["scale"]:g} to {src["units"]}, rate {src["sample_rate_hz"]:g} Hz '
              f'({src["rate_source"]})')
    if r['damage']:
        print(f'  warning: {r["damage"]}')
    if r['n_bad_frames'] or r['n_gaps']:
        print(f'  {r["n_bad_frames"]} malformed frames skipped, {r["n_gaps"]} gaps')
    if r['width_m'] is None:
        snr = f', impact-to-noise ratio {r["snr"]:.2g}' if r['snr'] is not None else ''
        print(f'  no estimate: {r["n_passes"]} passages, {r["n_rejected"]} rejected, '
              f'flags {", ".join(r["flags"]) or "none"}{snr}')
        return
    lo, hi = r['width_ci_m']
    tti = f'{r["tti_s"] * 1e3:.4f} ms' if r['tti_s'] is not None else 'none resolved'
    print(f'  spall width {r["width_m"] * 1e3:.4f} mm (95% interval {lo * 1e3:.4f}-'
          f'{hi * 1e3:.4f} mm, {r["method"]}), A-to-D {tti}')
    if r['basis'] == 'ensemble':
        print(f'  from the ensemble of {r["n_passes"]} aligned passages (single passages '
              f'drown in noise; impact-to-noise ratio {r["snr"]:.2g})')
    if r['chain_modes_hz']:
        print('  measurement chain equalised: modes at '
              + ', '.join(f'{f:.0f}' for f in r['chain_modes_hz']) + ' Hz')
    if r['chain_ringing_hz']:
        print("  measurement chain not undone: the impacts' average rings at "
              + ', '.join(f'{f:.0f}' for f in r['chain_ringing_hz']) + ' Hz')
    if r['machine_tones_hz']:
        print('  machine tones left out of its fit: '
              + ', '.join(f'{f:.0f}' for f in r['machine_tones_hz']) + ' Hz')
    print(f'  {r["n_passes"]} passages, {r["n_rejected"]} rejected; flags: '
          f'{", ".join(r["flags"]) or "none"}')
    if r['growth_rate_m_s'] is not None:
        lo, hi = r['growth_rate_ci_m_s']
        tte = r['time_to_error_s']
        left = (f'; {args_error(r)} mm reached in {tte / 3600:.4g} h at that rate'
                if tte is not None else '; not growing')
        print(f'  growth {r["growth_rate_m_s"] * 3.6e6:.4g} mm/h (95% interval '
              f'{lo * 3.6e6:.4g} to {hi * 3.6e6:.4g} mm/h){left}')
    truth = r.get('truth') or {}
    if truth.get('growth_rate_m_s'):
        g = truth['growth_rate_m_s']
        got = r['growth_rate_m_s']
        error = f': rate error {100 * (got / g - 1):+.2f}%' if got is not None else ''
        print(f'  simulated width {truth["width_m"] * 1e3:g} mm at the start, growing '
              f'{g * 3.6e6:.4g} mm/h{error}')
    elif 'width_m' in truth:
        print(f'  simulated width {truth["width_m"] * 1e3:g} mm: error '
              f'{100 * (r["width_m"] / truth["width_m"] - 1):+.2f}%')
