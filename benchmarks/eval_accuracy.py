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
Accuracy of the spall-width estimate on the project's general model (issue 5).

Table 1 bearing; widths 0.75-4.5 mm; inner rings of 14.37, 40 and 110 kg (radial
load m_i g); shaft speeds 10, 20 and 40 rps; 2 s of signal each; without noise and
with white noise whose std is 10% of the impact peak of that run's clean signal
(the acceleration extreme at D, median over the clean run's passages, or the depth of
the impact's sharp part where that is larger; the deepest trough where no ball flies).
For every run the same frames go through the estimator with each method; the
table gives the mean absolute width error per method, and the worst case.

Run: .venv/bin/python benchmarks/eval_accuracy.py [--seconds S] [--workers N] [--csv FILE]
     [--cache DIR] [--sample-rate HZ] [--resonance-hz HZ]

The measurement-chain grid (issue 12): ``--chain all`` (or one chain's name) runs the
grid through each chain of :data:`CHAINS` with the default method only: structural modes
applied to the cached model signal at the output rate (the simulator applies them at its
4x cell rate, before the anti-aliasing; the same filters), gear and shaft tones, cage
slip and speed drift (simulated anew); noise 10% of the impact as above. ``--source
pheno`` uses the phenomenological generator (known A and D, no dynamics) instead of the
general model, at 20 rps with widths 1-4.5 mm: a source the equaliser was not tuned on
(its speed drift is a random walk held 0.5 s at a time, each step's passages at their own
period and A-to-D time: :func:`pheno_drifting`).

The warming grid (issue 12, a mount that changes with temperature): ``--warming --seconds
10`` runs the grid through a 5 kHz and an 8 kHz mount whose frequencies drift by
``--warm-shift`` (time constant ``--warm-seconds``), the estimate of the last 4 s with the
equaliser's refits (every 5 s) and without them.
"""

import argparse
from concurrent.futures import ProcessPoolExecutor
import csv
import itertools
import os

import numpy as np
from scipy import signal
from spall_estimator.detection.ensemble import EnsembleSettings
from spall_estimator.detection.equaliser import EqualiserSettings
from spall_estimator.estimation.estimator import SpallEstimator, timing_model
from spall_estimator.physics.bearing import Bearing
from spall_estimator.simulation.chain import Mode, ModeFilter, through_modes, Tones, warmed
from spall_estimator.simulation.phenomenological import passage_signal
from spall_estimator.simulation.sensor import SensorOptions
from spall_estimator.simulation.simulator import BearingSimulator

WIDTHS = (0.75e-3, 1e-3, 1.5e-3, 2e-3, 3e-3, 4.5e-3)
MASSES = (14.37, 40.0, 110.0)
SPEEDS = (10.0, 20.0, 40.0)
METHODS = ('polar-exact', 'polar', 'cartesian', 'reference', 'arc')
RESONANCE_DAMPING = 0.05

#: the chain grid: name -> dict(modes, gear (teeth, amplitudes), slip, drift)
CHAINS = {f'{f / 1e3:g}kHz_z{z:g}': {'modes': (Mode(f, z),)}
          for f in (2000.0, 3000.0, 5000.0, 8000.0, 12000.0, 20000.0) for z in (0.02, 0.05, 0.2)}
CHAINS.update({
    'housing_3k_9k': {'modes': (Mode(3000.0, 0.05), Mode(9000.0, 0.05))},
    'housing_3_6_11k': {'modes': (Mode(3000.0, 0.02), Mode(6000.0, 0.05), Mode(11000.0, 0.03))},
    'mount_10k_gear': {'modes': (Mode(10000.0, 0.05),), 'gear': (37, (2.0, 1.0, 0.5)),
                       'shaft': (1.0, 0.5)},
    # a motor drive beside the bearing: an 8 kHz PWM carrier with sidebands at 2 and 4
    # times the electrical frequency of a 4-pole-pair motor, behind a 10 kHz mount
    'mount_10k_pwm': {'modes': (Mode(10000.0, 0.05),), 'pwm': (8000.0, (3.0, 1.5, 0.6), 4)},
    'slip_1pct': {'slip': 0.01},
    'slip_2pct': {'slip': 0.02, 'modes': (Mode(5000.0, 0.05),)},
    'drift_3pct': {'drift': 0.03, 'slip': 0.01},
})


def simulate(width, mass, hz, seconds, cache, fs=51200.0, resonance_hz=0.0):
    """Clean signal of one run [m/s^2] and its sample rate [Hz], from the cache if there."""
    path = None
    if cache:
        os.makedirs(cache, exist_ok=True)
        rate = '' if fs == 51200.0 else f'_{fs:g}sps'
        rate += f'_res{resonance_hz:g}' if resonance_hz else ''
        path = os.path.join(cache, f'{width * 1e6:.0f}um_{mass:g}kg_{hz:g}hz_{seconds:g}s'
                            f'{rate}.npy')
        if os.path.exists(path):
            return np.load(path), fs
    bearing = Bearing(inner_mass=mass)
    sensor = SensorOptions(resonance_hz=resonance_hz, resonance_damping=RESONANCE_DAMPING)
    sim = BearingSimulator(bearing, width, hz, mass * bearing.gravity, sample_rate=fs,
                           sensor=sensor)
    clean = sim.read(int(seconds * sim.sample_rate))
    if path:
        np.save(path, clean)
    return clean, sim.sample_rate


#: flags that say an estimate may be wrong (chain grid)
HONEST = ('chain_not_equalised', 'low_detection_rate', 'timing_scattered',
          'ensemble_disagrees')


def with_tones(x, fs, hz, chain):
    """Return the signal with the chain's shaft, gear-mesh and PWM tones added."""
    teeth, amps = chain.get('gear', (0, ()))
    tones = Tones(chain.get('shaft', ()), teeth, amps, *chain.get('pwm', (0.0, (), 2)))
    return x + tones.process(x.size, fs, hz) if tones.active else x


def chain_signal(width, mass, hz, seconds, cache, fs, chain):
    """Return the clean signal of one run through one chain, and its frames' speeds."""
    slip, drift = chain.get('slip', 0.0), chain.get('drift', 0.0)
    if slip or drift:
        bearing = Bearing(inner_mass=mass)
        sensor = SensorOptions(slip=slip, speed_drift=drift, drift_seconds=1.0)
        sim = BearingSimulator(bearing, width, hz, mass * bearing.gravity, sample_rate=fs,
                               sensor=sensor, seed=int(width * 1e6))
        frames = list(sim.frames(1024, int(seconds * fs) // 1024))
        x = np.concatenate([f.samples for f in frames])
        speeds = [f.shaft_hz for f in frames]
    else:
        x, _ = simulate(width, mass, hz, seconds, cache, fs)
        speeds = [hz] * (x.size // 1024)
    flat = x
    x = through_modes(x, fs, chain.get('modes', ()))
    x = with_tones(x, fs, hz, chain)
    return x, speeds, flat


def pheno_tti(bearing, hz, load, width):
    """Give the A-to-D time the phenomenological passages of a width get [s] (the model's)."""
    tm = timing_model(bearing, hz, load)
    return float(np.interp(width, tm.widths, tm.tti_ad))


#: the phenomenological source's speed drift: one speed per this much stream [s]
PHENO_DRIFT_STEP = 0.5
#: ... drifting with this correlation time, as the simulator's drift_seconds [s]
PHENO_DRIFT_SECONDS = 1.0


def pheno_drifting(width, mass, hz, seconds, fs, chain):
    """
    Return a phenomenological run on a drifting shaft, its frames' speeds, its flat signal.

    The speed is held for PHENO_DRIFT_STEP at a time and drifts between the steps as a
    first-order random process of relative std ``chain['drift']`` and correlation time
    PHENO_DRIFT_SECONDS; each step's passages have that speed's ball-pass period and A-to-D
    time (the timing model's, as the grid's), the train carried on from step to step (the
    passage that straddles a step loses its impact).
    """
    bearing = Bearing(inner_mass=mass)
    load = mass * bearing.gravity
    modes = tuple(m for m in chain.get('modes', ()) if m.frequency < 2.0 * fs)
    rng = np.random.default_rng([int(width * 1e6), int(mass), int(hz), 0xD])
    steps = int(np.ceil(seconds / PHENO_DRIFT_STEP))
    keep = np.exp(-PHENO_DRIFT_STEP / PHENO_DRIFT_SECONDS)
    u = [float(rng.normal())]
    for _ in range(steps - 1):
        u.append(keep * u[-1] + np.sqrt(1.0 - keep ** 2) * float(rng.normal()))
    xs, flats, step_hz = [], [], []
    first = 2e-3
    for k, v in enumerate(u):
        h = hz * (1.0 + chain['drift'] * v)
        tad = pheno_tti(bearing, h, load, width)
        period = 1.0 / bearing.ball_pass_frequency_outer(h)
        opts = {'slip': chain.get('slip', 0.0), 'seed': int(width * 1e6) + k, 'first': first}
        x, t_a = passage_signal(fs, PHENO_DRIFT_STEP, period, tad, modes=modes, **opts)
        flat, _ = passage_signal(fs, PHENO_DRIFT_STEP, period, tad, **opts)
        xs.append(x)
        flats.append(flat)
        step_hz.append(h)
        first = (t_a[-1] if t_a else first) + period - PHENO_DRIFT_STEP
    n = int(round(seconds * fs))
    x = with_tones(np.concatenate(xs)[:n], fs, hz, chain)
    speeds = [step_hz[min(int(k / fs / PHENO_DRIFT_STEP), steps - 1)]
              for k in range(0, n - 1023, 1024)]
    return x, speeds, np.concatenate(flats)[:n]


def pheno_signal(width, mass, hz, seconds, fs, chain):
    """Return the phenomenological signal of one run (known A-to-D time, the chain's modes)."""
    if chain.get('drift', 0.0):
        return pheno_drifting(width, mass, hz, seconds, fs, chain)
    bearing = Bearing(inner_mass=mass)
    tad = pheno_tti(bearing, hz, mass * bearing.gravity, width)
    modes = tuple(m for m in chain.get('modes', ()) if m.frequency < 2.0 * fs)
    period = 1.0 / bearing.ball_pass_frequency_outer(hz)
    x, _ = passage_signal(fs, seconds, period, tad, slip=chain.get('slip', 0.0), modes=modes,
                          seed=int(width * 1e6))
    flat, _ = passage_signal(fs, seconds, period, tad, slip=chain.get('slip', 0.0),
                             seed=int(width * 1e6))
    x = with_tones(x, fs, hz, chain)
    return x, [hz] * (x.size // 1024), flat


def source_signal(source, width, mass, hz, seconds, cache, fs, chain):
    """Return one run's signal through the chain, its frames' speeds and its flat signal."""
    if source == 'pheno':
        return pheno_signal(width, mass, hz, seconds, fs, chain)
    return chain_signal(width, mass, hz, seconds, cache, fs, chain)


def run_all(fn, cases, workers, csv_path=None, chunksize=1):
    """Run ``fn`` over the cases on ``workers`` processes; write every row to ``csv_path``."""
    with ProcessPoolExecutor(max_workers=workers) as pool:
        rows = [r for batch in pool.map(fn, cases, chunksize=chunksize) for r in batch]
    if csv_path:
        with open(csv_path, 'w', newline='') as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    return rows


def impact_peak(flat, fs, bearing, load, speeds):
    """
    Impact peak of a clean signal [m/s^2], the reference of the noise levels.

    The acceleration extreme at D, median over the passages the detector finds without
    the equaliser, or the depth of the impact's sharp part where that is larger; the
    deepest trough where no ball flies.
    """
    probe = SpallEstimator(bearing, fs, load, window_passes=10_000,
                           equaliser=EqualiserSettings(enabled=False),
                           ensemble=EnsembleSettings(enabled=False))
    for j, k in enumerate(range(0, flat.size - 1023, 1024)):
        probe.process(flat[k:k + 1024], k / fs, speeds[j])
    at_d = [np.abs(flat[max(i - 1, 0):i + 2]).max()
            for i in (int(round(p.t_d * fs)) for p in probe.passes)]
    return max(float(np.median(at_d)), probe.estimate().impact_peak) if at_d \
        else float(-flat.min())


def oracle_inverse(sig, flat, fs, chain, noise_std):
    """
    Undo the chain's modes with the best linear inverse knowing them (Wiener, offline).

    ``conj(H) S / (|H|^2 S + N)`` on the whole run: ``H`` the modes' response (known),
    ``S`` the spectrum of the signal before the chain (known), ``N`` the white noise's.
    What the detector then makes of it bounds what any equaliser could give it.
    """
    n = sig.size
    f = np.fft.rfftfreq(n, 1.0 / fs)
    h = np.ones(f.size, dtype=complex)
    s = 2j * np.pi * f
    for mode in chain.get('modes', ()):
        # the analogue mode, (1 - g) + g T(s), as through_modes applies it
        w = 2.0 * np.pi * mode.frequency
        zw = 2.0 * mode.damping * w
        h *= (1.0 - mode.gain) + mode.gain * (zw * s + w * w) / (s * s + zw * s + w * w)
    fx, pxx = signal.welch(flat, fs, nperseg=1024)
    s_x = np.interp(f, fx, pxx) * n * fs / 2.0          # |X|^2 scale of an rfft of n samples
    s_n = max(noise_std ** 2 * n, 1e-9 * float(s_x.max()))
    g = np.conj(h) * s_x / (np.abs(h) ** 2 * s_x + s_n)
    return np.fft.irfft(np.fft.rfft(sig) * g, n)


def run_chain_case(case):
    """One run of the chain grid: clean and noisy, default method."""
    width, mass, hz, seconds, cache, fs, name, source, equalise = case
    oracle = equalise == 'oracle'
    equalise = bool(equalise) and not oracle
    chain = CHAINS[name]
    bearing = Bearing(inner_mass=mass)
    load = mass * bearing.gravity
    x, speeds, flat = source_signal(source, width, mass, hz, seconds, cache, fs, chain)

    def feed(sig, equalise):
        est = SpallEstimator(bearing, fs, load, window_passes=10_000,
                             equaliser=EqualiserSettings(enabled=equalise))
        for j, k in enumerate(range(0, sig.size - 1023, 1024)):
            est.process(sig[k:k + 1024], k / fs, speeds[j])
        return est

    # the same noise as the main table's: 10% of the ring's impact (the extreme at D of
    # the signal before the chain, found without the equaliser), now behind the chain
    probe = feed(flat, False)
    at_d = [np.abs(flat[max(i - 1, 0):i + 2]).max()
            for i in (int(round(p.t_d * fs)) for p in probe.passes)]
    peak = max(float(np.median(at_d)), probe.estimate().impact_peak) if at_d \
        else float(-flat.min())
    rng = np.random.default_rng(int(width * 1e6) + int(mass) * 7 + int(hz))
    rows = []
    for label in ('clean', 'noisy'):
        sig = x if label == 'clean' else x + rng.normal(0.0, 0.1 * peak, x.size)
        if oracle:
            sig = oracle_inverse(sig, flat, fs, chain, 0.0 if label == 'clean' else 0.1 * peak)
        e = feed(sig, equalise).estimate()
        rows.append({'chain': name, 'source': source, 'rate': fs, 'width_mm': width * 1e3,
                     'mass_kg': mass, 'shaft_hz': hz, 'noise': label,
                     'estimate_mm': e.width * 1e3, 'error_pct': 100.0 * (e.width / width - 1.0),
                     'ci_low_mm': e.ci[0] * 1e3, 'ci_high_mm': e.ci[1] * 1e3,
                     'basis': e.basis, 'n_passes': e.n_passes, 'flags': ' '.join(e.flags),
                     'modes_hz': ' '.join(f'{m.frequency:.0f}' for m in e.chain_modes),
                     'tones_hz': ' '.join(f'{f:.0f}' for f in e.chain_tones),
                     'sharpness': e.sharpness, 'flight_ring': e.flight_ring})
    return rows


def chain_grid(source):
    """Return the ``(width [m], inner-ring mass [kg], shaft speed [Hz])`` runs of a source."""
    if source == 'pheno':
        return [(w, 14.37, 20.0) for w in (1e-3, 1.5e-3, 2e-3, 3e-3, 4.5e-3)] + \
            [(w, 110.0, 40.0) for w in (1.5e-3, 2e-3, 3e-3, 4.5e-3)]
    return list(itertools.product(WIDTHS, MASSES, SPEEDS))


def chain_counts(sel):
    """
    Score runs as the chain tables do.

    :returns: ``(errors [%], runs flagged, runs more than 10% off unflagged)``: a run
        without an estimate counts 100%, a bound claim as :func:`claim_error` scores it.
    """
    errs = np.array([claim_error(r) for r in sel])
    errs = np.where(np.isfinite(errs), errs, 100.0)
    flagged = sum(any(f in r['flags'] for f in HONEST) for r in sel)
    bad = sum(e > 10.0 and not any(f in r['flags'] for f in HONEST + ('few_passes',))
              and not is_bound(r) for e, r in zip(errs, sel))
    return errs, flagged, bad


#: mounts of the warming grid (``--warming``): each softens by ``--warm-shift`` as the
#: machine warms, with the time constant ``--warm-seconds``
WARMING = {'mount_5k_warming': Mode(5000.0, 0.05), 'mount_8k_warming': Mode(8000.0, 0.02)}


def warming_signal(x, fs, mode, shift, tau, oversample=4):
    """Return ``x`` through a mode whose frequency warms (retuned every 1024 samples)."""
    fine = signal.resample_poly(x, oversample, 1)
    stage = ModeFilter(oversample * fs, mode)
    block = 1024 * oversample
    for k in range(0, fine.size, block):
        stage.retune(warmed(mode, shift, tau, k / (oversample * fs)))
        fine[k:k + block] = stage.process(fine[k:k + block])
    return signal.resample_poly(fine, 1, oversample)[:x.size]


def run_warming_case(case):
    """One run of the warming grid: clean and noisy, refits on and off, the last 4 s."""
    width, mass, hz, seconds, cache, fs, name, source, shift, tau = case
    bearing = Bearing(inner_mass=mass)
    load = mass * bearing.gravity
    _, speeds, flat = source_signal(source, width, mass, hz, seconds, cache, fs, {})
    mode = WARMING[name]
    x = warming_signal(flat, fs, mode, shift, tau)
    warm = warmed(mode, shift, tau, seconds).frequency
    peak = impact_peak(flat, fs, bearing, load, speeds)
    rng = np.random.default_rng(int(width * 1e6) + int(mass) * 7 + int(hz))
    rows = []
    for label in ('clean', 'noisy'):
        sig = x if label == 'clean' else x + rng.normal(0.0, 0.1 * peak, x.size)
        for update in (EqualiserSettings().update_seconds, 1e9):
            est = SpallEstimator(bearing, fs, load, window_seconds=4.0,
                                 equaliser=EqualiserSettings(update_seconds=update))
            for j, k in enumerate(range(0, sig.size - 1023, 1024)):
                est.process(sig[k:k + 1024], k / fs, speeds[j])
            e = est.estimate()
            near = min((m.frequency for m in e.chain_modes),
                       key=lambda f: abs(f - warm), default=np.nan)
            rows.append({'chain': name, 'source': source, 'width_mm': width * 1e3,
                         'mass_kg': mass, 'shaft_hz': hz, 'noise': label,
                         'refits': update < 1e9, 'estimate_mm': e.width * 1e3,
                         'error_pct': 100.0 * (e.width / width - 1.0),
                         'n_passes': e.n_passes, 'flags': ' '.join(e.flags),
                         'warm_hz': warm, 'mode_hz': near,
                         'mode_error_pct': 100.0 * (near / warm - 1.0)})
    return rows


def warming_main(args) -> None:
    """Run the warming grid and print its table."""
    grid = chain_grid(args.source)
    cases = [(w, m, s, args.seconds, args.cache, args.sample_rate, name, args.source,
              args.warm_shift, args.warm_seconds) for name in WARMING for w, m, s in grid]
    rows = run_all(run_warming_case, cases, args.workers, args.csv, chunksize=4)
    print(f'warming grid, source {args.source}, {len(grid)} runs of {args.seconds:g} s per mount '
          f"at {args.sample_rate:g} Hz, the mounts' frequencies shifted by "
          f'{args.warm_shift:+g} with a time constant of {args.warm_seconds:g} s; estimate of '
          "the last 4 s, method polar-exact; 'mode error': the equaliser's nearest mode "
          'against the warm frequency at the end; "flagged": chain_not_equalised, '
          'low_detection_rate, timing_scattered or ensemble_disagrees; a bound claim scores '
          'as in the main table')
    print(f'{"mount":<18}{"noise":<7}{"refits":<8}{"mean |err| %":>13}{"max |err| %":>12}'
          f'{"flagged":>9}{"unflagged >10%":>16}{"mean |mode error| %":>21}')
    for name in WARMING:
        for label in ('clean', 'noisy'):
            for refits in (True, False):
                sel = [r for r in rows if r['chain'] == name and r['noise'] == label
                       and r['refits'] == refits]
                errs, flagged, bad = chain_counts(sel)
                merr = np.array([abs(r['mode_error_pct']) for r in sel])
                found = np.isfinite(merr)
                mode_text = f'{merr[found].mean():.2f} ({found.sum()} found)' if found.any() \
                    else 'none found'
                print(f'{name:<18}{label:<7}{"on" if refits else "off":<8}{errs.mean():>13.2f}'
                      f'{errs.max():>12.2f}{flagged:>9}{bad:>16}{mode_text:>21}')


#: flags that withhold or qualify an estimate in the noise grid
NOISE_HONEST = ('noise_unresolved', 'few_passes', 'chain_not_equalised', 'low_detection_rate',
                'timing_scattered', 'ensemble_disagrees')


def run_noise_case(case):
    """One run of the noise grid: white noise at each impact-to-noise ratio."""
    width, mass, hz, seconds, cache, fs, name, source, ratios = case
    chain = CHAINS.get(name, {})
    bearing = Bearing(inner_mass=mass)
    load = mass * bearing.gravity
    x, speeds, flat = source_signal(source, width, mass, hz, seconds, cache, fs, chain)
    peak = impact_peak(flat, fs, bearing, load, speeds)
    rng = np.random.default_rng(int(width * 1e6) + int(mass) * 7 + int(hz) + 1)
    white = rng.normal(0.0, 1.0, x.size)
    rows = []
    for ratio in ratios:
        est = SpallEstimator(bearing, fs, load, window_passes=10_000)
        sig = x + white * (peak / ratio)
        for j, k in enumerate(range(0, sig.size - 1023, 1024)):
            est.process(sig[k:k + 1024], k / fs, speeds[j])
        e = est.estimate()
        rows.append({'chain': name, 'source': source, 'ratio': ratio, 'rate': fs,
                     'width_mm': width * 1e3, 'mass_kg': mass, 'shaft_hz': hz,
                     'estimate_mm': e.width * 1e3,
                     'error_pct': 100.0 * (e.width / width - 1.0),
                     'ci_low_mm': e.ci[0] * 1e3, 'ci_high_mm': e.ci[1] * 1e3,
                     'n_passes': e.n_passes, 'basis': e.basis, 'snr': e.snr,
                     'line_db': e.line_db, 'sharpness': e.sharpness,
                     'flight_ring': e.flight_ring, 'flags': ' '.join(e.flags)})
    return rows


def noise_main(args) -> None:
    """Run the noise grid (issue 16) and print its table."""
    ratios = [float(v) for v in args.noise_ratios.split(',')]
    names = (args.chain or 'flat').split(',')
    for name in names:
        if name != 'flat' and name not in CHAINS:
            raise SystemExit(f'unknown chain {name!r}: use flat or one of {", ".join(CHAINS)}')
    if args.source == 'pheno':
        grid = [(w, m, s) for w in (1e-3, 1.5e-3, 2e-3, 3e-3, 4.5e-3)
                for m, s in ((14.37, 10.0), (14.37, 20.0), (40.0, 20.0), (110.0, 40.0))]
    else:
        grid = list(itertools.product(WIDTHS, MASSES, SPEEDS))
    cases = [(w, m, s, args.seconds, args.cache, args.sample_rate, name, args.source, ratios)
             for name in names for w, m, s in grid]
    rows = run_all(run_noise_case, cases, args.workers, args.csv)
    print(f'noise grid, source {args.source}, {len(grid)} runs of {args.seconds:g} s per chain '
          f'at {args.sample_rate:g} Hz, method polar-exact; white noise of std impact peak / '
          'ratio. "width": runs with a width (a bound claim, below_lower_bound or '
          'flight_unresolved, scores as in the main table); "withheld": no width '
          '(noise_unresolved, few_passes); "qualified": a width with chain_not_equalised, '
          'low_detection_rate, timing_scattered or ensemble_disagrees; "bound": widths that '
          'are a bound claim; '
          '"bad": a width more than 5% off with none of these flags')
    print(f'{"chain":<16}{"ratio":>6}{"width":>7}{"ensemble":>9}{"mean |err| %":>13}'
          f'{"<=3%":>6}{"<=5%":>6}{"max |err| %":>12}{"withheld":>9}{"qualified":>10}'
          f'{"bound":>6}{"bad":>5}{"median snr":>11}')
    for name in names:
        for ratio in ratios:
            sel = [r for r in rows if r['chain'] == name and r['ratio'] == ratio]
            have = [r for r in sel if np.isfinite(r['estimate_mm'])]
            errs = np.array([claim_error(r) for r in have]) if have else np.zeros(0)
            qualified = [any(f in r['flags'] for f in NOISE_HONEST) for r in have]
            bound = [is_bound(r) for r in have]
            bad = sum(e > 5.0 and not q and not b for e, q, b in zip(errs, qualified, bound))
            snr = np.nanmedian([r['snr'] for r in sel]) if sel else np.nan
            mean = f'{errs.mean():.2f}' if errs.size else '-'
            worst = f'{errs.max():.2f}' if errs.size else '-'
            print(f'{name:<16}{ratio:>6g}{len(have):>7}'
                  f'{sum(r["basis"] == "ensemble" for r in have):>9}{mean:>13}'
                  f'{int((errs <= 3.0).sum()):>6}{int((errs <= 5.0).sum()):>6}{worst:>12}'
                  f'{len(sel) - len(have):>9}{sum(qualified):>10}{sum(bound):>6}{bad:>5}'
                  f'{snr:>11.2f}')


def chain_main(args) -> None:
    """Run the chain grid and print its table."""
    names = list(CHAINS) if args.chain == 'all' else args.chain.split(',')
    for name in names:
        if name not in CHAINS:
            raise SystemExit(f'unknown chain {name!r}: use all or one of {", ".join(CHAINS)}')
    grid = chain_grid(args.source)
    mode = 'oracle' if args.oracle else not args.no_equalise
    cases = [(w, m, s, args.seconds, args.cache, args.sample_rate, name, args.source, mode)
             for name in names for w, m, s in grid]
    rows = run_all(run_chain_case, cases, args.workers, args.csv, chunksize=4)
    print(f'chain grid, source {args.source}, {len(grid)} runs of {args.seconds:g} s per chain '
          f'at {args.sample_rate:g} Hz, method polar-exact, equaliser '
          f'{"oracle" if args.oracle else "off" if args.no_equalise else "on"}; '
          'a bound claim (below_lower_bound, flight_unresolved) scores as '
          'in the main table; "flagged": chain_not_equalised, low_detection_rate, '
          'timing_scattered or ensemble_disagrees; '
          '"unflagged >10%": runs more than 10% off with neither, nor a bound claim or '
          'few_passes (no estimate); "bounds": bound claims; "wrong bound": bound claims more '
          'than 10% under the true width with neither flag)')
    print(f'{"chain":<18}{"noise":<7}{"mean |err| %":>13}{"max |err| %":>12}'
          f'{"flagged":>11}{"unflagged >10%":>16}{"bounds":>8}{"wrong bound":>13}')
    for label in ('clean', 'noisy'):
        allerr = []
        for name in names:
            sel = [r for r in rows if r['chain'] == name and r['noise'] == label]
            errs, flagged, bad = chain_counts(sel)
            allerr.extend(errs.tolist())
            wrong = sum(e > 10.0 and not any(f in r['flags'] for f in HONEST)
                        and is_bound(r) for e, r in zip(errs, sel))
            bounds = sum(is_bound(r) for r in sel)
            print(f'{name:<18}{label:<7}{errs.mean():>13.2f}{errs.max():>12.2f}{flagged:>11}'
                  f'{bad:>16}{bounds:>8}{wrong:>13}')
        print(f'{"all chains":<18}{label:<7}{np.mean(allerr):>13.2f}{np.max(allerr):>12.2f}')


def run_case(case):
    width, mass, hz, seconds, cache, rate, resonance_hz = case
    bearing = Bearing(inner_mass=mass)
    load = mass * bearing.gravity
    clean, fs = simulate(width, mass, hz, seconds, cache, rate, resonance_hz)
    n = clean.size

    def feed(x, method, equalise=True):
        est = SpallEstimator(bearing, fs, load, method=method, window_passes=10_000,
                             equaliser=EqualiserSettings(enabled=equalise))
        for k in range(0, n - 1023, 1024):
            est.process(x[k:k + 1024], k / fs, hz)
        return est

    # the impact peak: the acceleration extreme at D (the clean run's passages, median)
    # a run whose balls do not fly has no impact: its deepest trough stands in for it.
    # The passages come from the detector without the equaliser, so the noise level is a
    # property of the signal, the same whatever the estimator under test does
    probe = feed(clean, 'polar-exact', equalise=False)
    at_d = [np.abs(clean[max(i - 1, 0):i + 2]).max()
            for i in (int(round(p.t_d * fs)) for p in probe.passes)]
    # (or the depth of its sharp part, where the impact strikes a ring still accelerating
    # upwards)
    peak = max(float(np.median(at_d)), probe.estimate().impact_peak) if at_d \
        else float(-clean.min())
    sigma = 0.1 * peak
    rng = np.random.default_rng(int(width * 1e6) + int(mass) * 7 + int(hz))
    noisy = clean + rng.normal(0.0, sigma, n)
    rows = []
    for label, x in (('clean', clean), ('noisy', noisy)):
        for method in METHODS:
            est = feed(x, method)
            e = est.estimate()
            rows.append({'width_mm': width * 1e3, 'mass_kg': mass, 'shaft_hz': hz,
                         'noise': label, 'noise_std': sigma if label == 'noisy' else 0.0,
                         'method': method, 'estimate_mm': e.width * 1e3,
                         'error_pct': 100.0 * (e.width / width - 1.0),
                         'ci_low_mm': e.ci[0] * 1e3, 'ci_high_mm': e.ci[1] * 1e3,
                         'n_passes': e.n_passes, 'n_rejected': e.n_rejected,
                         'flags': ' '.join(e.flags)})
    return rows


#: flags of an estimate that is an upper limit, "at most the width given": below the lower
#: bound (no ball flies), or flights too short to resolve (at most the corner width)
BOUND_FLAGS = ('below_lower_bound', 'flight_unresolved')


def is_bound(row) -> bool:
    """Whether a run's estimate is an upper limit (one of :data:`BOUND_FLAGS`)."""
    return any(f in row['flags'] for f in BOUND_FLAGS)


def claim_error(row):
    """Absolute error of a run [%]: a bound claim is right when the width is at most it."""
    if is_bound(row) and row['width_mm'] <= row['estimate_mm']:
        return 0.0
    return abs(row['error_pct'])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seconds', type=float, default=2.0)
    parser.add_argument('--workers', type=int, default=2)
    parser.add_argument('--csv', default=None, help='write every run to this CSV file')
    parser.add_argument('--sample-rate', type=float, default=51200.0,
                        help='sample rate of the simulated sensor [Hz] (default 51200)')
    parser.add_argument('--resonance-hz', type=float, default=0.0,
                        help='a sensor resonance at this frequency [Hz] (damping ratio '
                        f'{RESONANCE_DAMPING:g}); default none')
    parser.add_argument('--cache', default=None,
                        help='keep the simulated signals in this folder and reuse them')
    parser.add_argument('--chain', default=None,
                        help='run the measurement-chain grid: all, or chain names joined by '
                        'commas (see CHAINS)')
    parser.add_argument('--source', default='general', choices=('general', 'pheno'),
                        help='signal source of the chain grid (default general)')
    parser.add_argument('--no-equalise', action='store_true',
                        help='chain grid without the blind equaliser (for comparison)')
    parser.add_argument('--oracle', action='store_true',
                        help='chain grid with the modes undone by their known Wiener inverse '
                        'instead of the blind equaliser: the bound of what equalising gives')
    parser.add_argument('--noise-ratios', default=None, metavar='R,R,...',
                        help='run the noise grid (issue 16) at these impact-to-noise ratios '
                        '(impact peak over the white noise std), through flat or the '
                        '--chain names (default flat)')
    parser.add_argument('--warming', action='store_true',
                        help='run the warming grid: the grid through mounts whose frequency '
                        'drifts as the machine warms, the equaliser refitting or not '
                        '(use --seconds 10)')
    parser.add_argument('--warm-shift', type=float, default=-0.1,
                        help="relative change of the mounts' frequencies once warm "
                        '(default -0.1)')
    parser.add_argument('--warm-seconds', type=float, default=1.0,
                        help='thermal time constant of the warming grid [s] (default 1)')
    args = parser.parse_args()
    if args.warming:
        warming_main(args)
        return
    if args.noise_ratios:
        noise_main(args)
        return
    if args.chain:
        chain_main(args)
        return
    cases = [(w, m, s, args.seconds, args.cache, args.sample_rate, args.resonance_hz)
             for w, m, s in itertools.product(WIDTHS, MASSES, SPEEDS)]
    rows = run_all(run_case, cases, args.workers, args.csv)
    sensor = f', sensor resonance {args.resonance_hz:g} Hz' if args.resonance_hz else ''
    print(f'{len(cases)} runs of {args.seconds:g} s at {args.sample_rate:g} Hz{sensor}: widths '
          f'{WIDTHS[0] * 1e3:g}-{WIDTHS[-1] * 1e3:g} mm, inner rings {MASSES} kg, speeds '
          f'{SPEEDS} rps')
    print('a run flagged below_lower_bound or flight_unresolved reports "at most the bound": '
          'its error is 0 when the '
          "true width is at most the bound, else the bound's; a run without an estimate "
          'counts as 100%. Last column: the bound taken as the width')
    print(f'{"method":<14}{"noise":<8}{"mean |err| %":>14}{"max |err| %":>13}'
          f'{"flagged":>9}{"worst case":>28}{"bound as width":>16}')
    for method in METHODS:
        for label in ('clean', 'noisy'):
            sel = [r for r in rows if r['method'] == method and r['noise'] == label]
            errs = np.array([claim_error(r) for r in sel])
            as_width = np.array([abs(r['error_pct']) for r in sel])
            errs = np.where(np.isfinite(errs), errs, 100.0)
            as_width = np.where(np.isfinite(as_width), as_width, 100.0)
            flagged = sum(is_bound(r) for r in sel)
            worst = sel[int(np.argmax(errs))]
            where = (f"{worst['width_mm']:g} mm {worst['mass_kg']:g} kg "
                     f"{worst['shaft_hz']:g} rps")
            print(f'{method:<14}{label:<8}{errs.mean():>14.2f}{errs.max():>13.2f}'
                  f'{flagged:>9}{where:>28}{as_width.mean():>16.2f}')
    for label in ('clean', 'noisy'):
        print(f'\npolar-exact, {label}: error % by width (rows) and inner ring / speed '
              '(B: flagged below the lower bound, U: flights unresolved)')
        heads = [f'{m:g}kg/{s:g}' for m, s in itertools.product(MASSES, SPEEDS)]
        print(f'{"width":>7} ' + ' '.join(f'{h:>9}' for h in heads))
        for w in WIDTHS:
            vals = []
            for m, s in itertools.product(MASSES, SPEEDS):
                r = next(r for r in rows if r['method'] == 'polar-exact' and r['noise'] == label
                         and r['width_mm'] == w * 1e3 and r['mass_kg'] == m
                         and r['shaft_hz'] == s)
                flag = 'B' if 'below_lower_bound' in r['flags'] else \
                    'U' if 'flight_unresolved' in r['flags'] else ' '
                vals.append(f"{r['error_pct']:>+8.2f}{flag}")
            print(f'{w * 1e3:>6.2f}  ' + ' '.join(vals))


if __name__ == '__main__':
    main()
