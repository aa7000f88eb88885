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
Users' own recordings: WAV, CSV/TXT, NPY/NPZ and MAT files of one acceleration channel.

:func:`read_recording` turns a file written by a DAQ, a data logger, numpy or
MATLAB into one channel of acceleration in m/s^2 and its sample rate:

- **WAV** (``scipy.io.wavfile``): integer PCM of any depth (8, 16, 24, 32 bit) as
  counts of that depth (a 24-bit file gives 24-bit counts, not scipy's left-justified
  32-bit ones), or float32/64 as stored; the rate from the header; several channels.
- **CSV/TXT**: comma, semicolon, tab or whitespace separated, with or without a header
  row; ``#`` comments. A column named ``time``/``t`` (also ``time_s``, ``t [s]``) gives
  the rate when none is passed (its mean step; a rate within 1 ppm of whole hertz is
  taken as whole).
- **NPY/NPZ**: 1-D, or samples x channels (a channel by index from 0); in an NPZ, an
  array by name.
- **MAT** v5/v7 (``scipy.io.loadmat``): a channel by variable name (``X100_DE_time``
  of the Case Western files); the first ``*_DE_time`` by default; a scalar ``*RPM``
  variable gives the shaft speed and ``fs``/``sample_rate`` the rate. (v7.3 is HDF5,
  which scipy does not read: save with ``-v7``.)

Raw values are multiplied by ``scale`` into ``units`` (``m/s2``, or ``g`` =
9.80665 m/s^2). Every problem is a :class:`RecordingError` with a one-line message
that names the file and what is wrong. The module never logs.
"""

from __future__ import annotations

from dataclasses import dataclass
import io
import math
from pathlib import Path
import re
import struct
from typing import Any, Iterator
import warnings

import numpy as np
import numpy.typing as npt

from spall_estimator.errors import RecordingError
from spall_estimator.transport import frames as ff

FORMATS = ('wav', 'csv', 'npy', 'mat')
UNITS = ('m/s2', 'g')
STANDARD_GRAVITY = 9.80665  # [m/s^2]
_EXTENSIONS = {'.wav': 'wav', '.csv': 'csv', '.txt': 'csv', '.tsv': 'csv', '.dat': 'csv',
               '.npy': 'npy', '.npz': 'npy', '.mat': 'mat'}
_TIME_COLUMN = re.compile(r'^\s*(t|time)\s*(_s|\[s\]|\(s\))?\s*$', re.IGNORECASE)
_RATE_NAMES = ('fs', 'sample_rate', 'sampling_rate', 'samplerate', 'sr')


@dataclass(frozen=True)
class Recording:
    """
    One channel of a recording, in SI units.

    :param samples: acceleration [m/s^2].
    :param sample_rate: [Hz].
    :param source: the file.
    :param format: ``wav``, ``csv``, ``npy`` or ``mat``.
    :param channel: the channel read: its name, or its index from 0 as text.
    :param units: units the scaled raw values were in (``m/s2`` or ``g``).
    :param scale: factor from the raw values into ``units`` [units per raw unit].
    :param rate_source: where the rate came from (``argument``, ``header``, ``time
        column`` or a variable's name).
    :param shaft_hz: shaft speed the file gives, if any [Hz].
    :param shaft_source: where it came from (a variable's name), if any.
    :param channels: names (or indices as text) of every channel of the file.
    """

    samples: npt.NDArray[np.float64]
    sample_rate: float
    source: str
    format: str  # noqa: A003 - the file format's name, as in the metadata
    channel: str
    units: str
    scale: float
    rate_source: str
    shaft_hz: float | None = None
    shaft_source: str | None = None
    channels: tuple[str, ...] = ()

    @property
    def duration(self) -> float:
        """Length of the recording [s]."""
        return self.samples.size / self.sample_rate

    def metadata(self) -> dict[str, Any]:
        """
        Describe where the samples came from, for a bag's custom metadata.

        :returns: file, format, channel, scale, units, rate and their sources.
        """
        return {'file': self.source, 'format': self.format, 'channel': self.channel,
                'scale': self.scale, 'units': self.units, 'sample_rate_hz': self.sample_rate,
                'rate_source': self.rate_source, 'shaft_hz': self.shaft_hz,
                'shaft_source': self.shaft_source, 'samples': int(self.samples.size)}


def format_of(path: str | Path, fmt: str | None = None) -> str:
    """
    Tell the format of a recording from ``fmt`` or the file's extension.

    :param path: the file.
    :param fmt: one of :data:`FORMATS`, or ``None`` for the extension's.
    :returns: the format.
    :raises RecordingError: for an unknown format or extension.
    """
    if fmt is not None:
        if fmt not in FORMATS:
            raise RecordingError(f"unknown format {fmt!r}: use one of {', '.join(FORMATS)}")
        return fmt
    ext = Path(path).suffix.lower()
    if ext not in _EXTENSIONS:
        raise RecordingError(f'{path}: cannot tell the format from the extension '
                             f"{ext or '(none)'!r}: pass --format ({', '.join(FORMATS)})")
    return _EXTENSIONS[ext]


def read_recording(path: str | Path, fmt: str | None = None, channel: str | None = None,
                   sample_rate: float | None = None, units: str = 'm/s2',
                   scale: float = 1.0) -> Recording:
    """
    Read one acceleration channel of a recording.

    :param path: the file.
    :param fmt: ``wav``, ``csv``, ``npy`` or ``mat``; from the extension if ``None``.
    :param channel: a name, or an index from 0 (as text or int); the file's first
        acceleration channel if ``None``.
    :param sample_rate: [Hz]; overrides the file's own rate; needed where the file
        gives none.
    :param units: ``m/s2`` or ``g``: what the raw values times ``scale`` are in.
    :param scale: raw values (counts, volts) to ``units`` [units per raw unit].
    :returns: the recording, samples in m/s^2.
    :raises RecordingError: for a missing, empty, truncated, non-numeric or unreadable
        file, an unknown channel, a missing or bad rate, or non-finite samples.
    """
    p = Path(path)
    kind = format_of(p, fmt)
    if units not in UNITS:
        raise RecordingError(f"unknown units {units!r}: use one of {', '.join(UNITS)}")
    if not (math.isfinite(scale) and scale != 0.0):
        raise RecordingError(f'scale must be a finite non-zero number, got {scale!r}')
    if sample_rate is not None and not (math.isfinite(sample_rate) and sample_rate > 0.0):
        raise RecordingError(f'sample rate must be a positive number of hertz, got '
                             f'{sample_rate!r}')
    if not p.exists():
        raise RecordingError(f'recording {p} does not exist')
    if not p.is_file():
        raise RecordingError(f'recording {p} is not a file')
    if p.stat().st_size == 0:
        raise RecordingError(f'recording {p} is empty')
    reader = {'wav': _read_wav, 'csv': _read_csv, 'npy': _read_npy, 'mat': _read_mat}[kind]
    try:
        wanted = None if channel is None else str(channel)
        raw, rate, rate_source, name, names, shaft = reader(p, wanted)
    except MemoryError as err:
        raise RecordingError(f'{p} is too large to read into memory') from err
    if sample_rate is not None:
        rate, rate_source = float(sample_rate), 'argument'
    if rate is None:
        raise RecordingError(f'{p} gives no sample rate: pass --sample-rate HZ'
                             + (" (or add a 'time' column)" if kind == 'csv' else ''))
    if not (math.isfinite(rate) and rate > 0.0):
        raise RecordingError(f'{p}: the sample rate {rate!r} Hz ({rate_source}) is not a '
                             'positive number')
    raw = np.asarray(raw, dtype=np.float64).reshape(-1)
    if raw.size < 2:
        raise RecordingError(f'{p} holds {raw.size} sample{"s" if raw.size != 1 else ""} '
                             f'in channel {name}: too short to estimate anything')
    bad = ~np.isfinite(raw)
    if bad.any():
        first = int(np.argmax(bad))
        raise RecordingError(f'{p}: channel {name} holds {int(bad.sum())} non-finite values '
                             f'(NaN or inf), the first at sample {first}')
    factor = scale * (STANDARD_GRAVITY if units == 'g' else 1.0)
    shaft_hz, shaft_source = shaft if shaft is not None else (None, None)
    return Recording(samples=raw * factor, sample_rate=float(rate), source=str(p),
                     format=kind, channel=name, units=units, scale=float(scale),
                     rate_source=rate_source, shaft_hz=shaft_hz, shaft_source=shaft_source,
                     channels=tuple(names))


def frames_of(recording: Recording, frame_size: int, start_ns: int = 0
              ) -> Iterator[ff.AccelFrame]:
    """
    Cut a recording into frames of the frame format.

    :param recording: the recording.
    :param frame_size: samples per frame [1]; the last frame may be shorter.
    :param start_ns: stamp of the first sample [ns].
    :returns: the frames, ``seq`` from 0, each stamped with its first sample's time.
    """
    if frame_size < 1:
        raise ValueError(f'frame_size must be at least 1, got {frame_size}')
    x = recording.samples
    for seq, i in enumerate(range(0, x.size, frame_size)):
        sec, nsec = ff.split_stamp(start_ns + int(round(i * 1e9 / recording.sample_rate)))
        yield ff.AccelFrame(sec, nsec, recording.sample_rate, seq, x[i:i + frame_size])


class RecordingStream:
    """
    A recording read as a bag is: frames and shaft speed in time order.

    Offers what :class:`spall_estimator.transport.bags.BagReader` offers to the
    commands (``items()``, ``truth``, ``damage``, ``source``), so ``estimate`` and
    ``report`` read recordings and bags alike.

    :param recording: the recording.
    :param shaft_hz: shaft speed [Hz] (overrides the file's), or None for the file's.
    :param start_ns: stamp of the first sample [ns].
    :param frame_size: samples per frame [1].
    """

    def __init__(self, recording: Recording, shaft_hz: float | None = None,
                 start_ns: int = 0, frame_size: int = 32768) -> None:
        self.recording = recording
        self.shaft_hz = shaft_hz if shaft_hz is not None else recording.shaft_hz
        self.start_ns = int(start_ns)
        self.frame_size = int(frame_size)
        self.truth: dict[str, Any] | None = None
        self.damage: str | None = None
        self.source = recording.metadata()
        #: where the speed of :meth:`items` comes from, for messages
        self.speed_source = 'argument' if shaft_hz is not None else \
            f'{recording.shaft_source} of the file'

    def items(self) -> Iterator[Any]:
        """
        Yield the shaft speed (if known) and then the frames.

        :returns: :class:`SpeedSample` and :class:`AccelFrame` items.
        """
        from spall_estimator.transport.bags import SpeedSample

        if self.shaft_hz is not None:
            yield SpeedSample(self.start_ns, float(self.shaft_hz))
        yield from frames_of(self.recording, self.frame_size, self.start_ns)


# --------------------------------------------------------------------- channels
def _pick(path: Path, names: list[str], channel: str | None, default: int) -> int:
    """Index of the channel named or numbered ``channel`` among ``names``."""
    if channel is None:
        return default
    if channel in names:
        return names.index(channel)
    if re.fullmatch(r'\d+', channel.strip()):
        k = int(channel)
        if k < len(names):
            return k
        raise RecordingError(f'{path} has no channel {k}: it has {len(names)} '
                             f"(0 to {len(names) - 1}: {', '.join(names)})")
    raise RecordingError(f"{path} has no channel {channel!r} (channels: {', '.join(names)})")


# -------------------------------------------------------------------------- WAV
def _wav_bits(path: Path) -> int | None:
    """Bits per sample from the ``fmt `` chunk (None if the walk fails)."""
    try:
        with open(path, 'rb') as f:
            head = f.read(12)
            if len(head) < 12 or head[:4] not in (b'RIFF', b'RF64') or head[8:12] != b'WAVE':
                return None
            while True:
                chunk = f.read(8)
                if len(chunk) < 8:
                    return None
                cid, size = chunk[:4], struct.unpack('<I', chunk[4:])[0]
                if cid == b'fmt ':
                    body = f.read(size)
                    return struct.unpack('<H', body[14:16])[0] if len(body) >= 16 else None
                f.seek(size + (size & 1), 1)
    except OSError:
        return None


def _read_wav(path: Path, channel: str | None):
    from scipy.io import wavfile

    try:
        with warnings.catch_warnings():
            warnings.simplefilter('error', wavfile.WavFileWarning)
            rate, data = wavfile.read(path)
    except wavfile.WavFileWarning as err:
        if 'EOF' in str(err):
            raise RecordingError(f'{path} is truncated: {err}') from err
        raise RecordingError(f'{path}: {err}') from err
    except (ValueError, struct.error, EOFError) as err:
        raise RecordingError(f'{path} is not a readable WAV file: {err}') from err
    data = np.asarray(data)
    if data.ndim == 1:
        data = data[:, None]
    names = [str(k) for k in range(data.shape[1])]
    k = _pick(path, names, channel, 0)
    x = data[:, k]
    if x.dtype.kind == 'u':  # 8-bit PCM is unsigned, centred on 128
        x = x.astype(np.int16) - 128
    elif x.dtype.kind == 'i':
        bits = _wav_bits(path)
        shift = x.dtype.itemsize * 8 - bits if bits else 0
        if 0 < shift < x.dtype.itemsize * 8:  # scipy left-justifies 24-bit into int32
            x = x >> shift
    return x, float(rate), 'header', names[k], names, None


# -------------------------------------------------------------------------- CSV
def _read_csv(path: Path, channel: str | None):
    try:
        text = path.read_text(encoding='utf-8-sig')
    except UnicodeDecodeError as err:
        raise RecordingError(f'{path} is not a text file (not UTF-8)') from err
    lines = [(n + 1, line) for n, line in enumerate(text.splitlines())
             if line.strip() and not line.lstrip().startswith('#')]
    if not lines:
        raise RecordingError(f'{path} holds no data rows')
    first = lines[0][1]
    delimiter = next((d for d in (',', ';', '\t') if d in first), None)

    def split(line: str) -> list[str]:
        return [f.strip() for f in (line.split(delimiter) if delimiter else line.split())]

    header = split(first)
    has_header = not all(_is_number(f) for f in header)
    names = header if has_header else [str(k) for k in range(len(header))]
    rows = lines[1:] if has_header else lines
    if not rows:
        raise RecordingError(f'{path} has a header row but no data rows')
    width = len(names)
    try:
        values = np.loadtxt(io.StringIO('\n'.join(line for _, line in rows)),
                            delimiter=delimiter, ndmin=2, dtype=np.float64)
        if values.shape[1] != width:
            raise ValueError('column count')
        return _columns(path, values, names, has_header, channel)
    except ValueError:
        pass  # find the offending line below, for the message
    values = np.empty((len(rows), width))
    for r, (number, line) in enumerate(rows):
        fields = split(line)
        if len(fields) != width:
            hint = ' (the file may be truncated)' if r == len(rows) - 1 else ''
            raise RecordingError(f'{path} line {number} has {len(fields)} fields, the '
                                 f'{"header" if has_header else "first row"} {width}{hint}')
        try:
            values[r] = [float(f) for f in fields]
        except ValueError as err:
            bad = next(f for f in fields if not _is_number(f))
            raise RecordingError(f'{path} line {number}: {bad!r} is not a number') from err
    return _columns(path, values, names, has_header, channel)


def _columns(path: Path, values: npt.NDArray[np.float64], names: list[str],
             has_header: bool, channel: str | None):
    width = len(names)
    time_col = next((k for k, n in enumerate(names) if has_header and _TIME_COLUMN.match(n)),
                    None)
    data_cols = [k for k in range(width) if k != time_col]
    if not data_cols:
        raise RecordingError(f'{path} has only a time column, no acceleration')
    k = _pick(path, names, channel, data_cols[0])
    rate, source = None, ''
    if time_col is not None:
        rate, source = _rate_of_times(path, values[:, time_col], names[time_col]), \
            f'time column {names[time_col]!r}'
    return values[:, k], rate, source, names[k], names, None


def _is_number(field: str) -> bool:
    try:
        float(field)
        return True
    except ValueError:
        return False


def _rate_of_times(path: Path, t: npt.NDArray[np.float64], name: str) -> float:
    if t.size < 2 or not np.all(np.isfinite(t)):
        raise RecordingError(f'{path}: the time column {name!r} needs two or more finite times')
    d = np.diff(t)
    if not np.all(d > 0.0):
        at = int(np.argmax(~(d > 0.0))) + 1
        raise RecordingError(f'{path}: the time column {name!r} does not increase at data row '
                             f'{at}')
    step = (t[-1] - t[0]) / (t.size - 1)
    med = float(np.median(d))
    # a lost or doubled sample moves one step by a whole step; printed times carry
    # rounding well below half a step unless printed with too few digits
    off = np.abs(d - med)
    if off.max() > 0.5 * med:
        at = int(np.argmax(off)) + 1
        raise RecordingError(f'{path}: the time column {name!r} is not evenly spaced (the '
                             f'step to data row {at} is {d[at - 1]:.6g} s, the median '
                             f'{med:.6g} s): pass --sample-rate to ignore it')
    rate = 1.0 / step
    # times printed with a few digits blur a whole-hertz rate by parts per billion
    return float(round(rate)) if abs(rate - round(rate)) <= 1e-6 * rate else rate


# -------------------------------------------------------------------------- NPY
def _read_npy(path: Path, channel: str | None):
    with open(path, 'rb') as f:
        magic = f.read(6)
    if magic != b'\x93NUMPY' and not magic.startswith(b'PK'):
        raise RecordingError(f'{path} is not a numpy file (no NPY or NPZ header)')
    try:
        loaded = np.load(path, allow_pickle=False)
    except (ValueError, EOFError, OSError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        if 'pickle' in reason:
            raise RecordingError(f'{path} holds Python objects, not plain numbers') from err
        raise RecordingError(f'{path} is truncated or damaged: {reason}') from err
    if isinstance(loaded, np.lib.npyio.NpzFile):
        with loaded:
            names = list(loaded.files)
            if not names:
                raise RecordingError(f'{path} holds no arrays')
            try:
                k = _pick(path, names, channel, 0)
                data, name = loaded[names[k]], names[k]
            except (ValueError, EOFError, OSError) as err:
                raise RecordingError(f'{path} is truncated or damaged: {err}') from err
        return _numeric(path, data, name), None, '', name, names, None
    data = _numeric(path, loaded, 'the array', vector=False)
    if data.ndim == 1:
        names = ['0']
        k = _pick(path, names, channel, 0)
        return data, None, '', '0', names, None
    if data.ndim != 2:
        raise RecordingError(f'{path} holds a {data.ndim}-D array {data.shape}: expected 1-D '
                             'or samples x channels')
    if data.shape[0] < data.shape[1]:
        raise RecordingError(f'{path} holds {data.shape[0]} x {data.shape[1]} values: expected '
                             'samples x channels, with more samples than channels (transpose '
                             'it)')
    names = [str(k) for k in range(data.shape[1])]
    k = _pick(path, names, channel, 0)
    return data[:, k], None, '', names[k], names, None


def _numeric(path: Path, data: Any, name: str, vector: bool = True) -> npt.NDArray[Any]:
    data = np.asarray(data)
    if data.dtype.kind not in 'iuf':
        raise RecordingError(f'{path}: {name} holds {data.dtype} values, not numbers')
    if vector:
        if data.ndim > 2 or (data.ndim == 2 and min(data.shape) != 1):
            raise RecordingError(f'{path}: {name} is {" x ".join(map(str, data.shape))}, not '
                                 'one channel')
        data = data.reshape(-1)
    return data


# -------------------------------------------------------------------------- MAT
def _read_mat(path: Path, channel: str | None):
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError

    with open(path, 'rb') as f:
        head = f.read(128)
    if b'MATLAB 7.3' in head:
        raise RecordingError(f'{path} is a MAT v7.3 (HDF5) file, which scipy cannot read: '
                             "save it with save(..., '-v7')")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore')
            doc = loadmat(path)
    except (MatReadError, ValueError, TypeError, OSError, EOFError, struct.error,
            NotImplementedError) as err:
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise RecordingError(f'{path} is not a readable MAT file (truncated or damaged?): '
                             f'{reason}') from err
    variables = {k: np.asarray(v) for k, v in doc.items() if not k.startswith('__')}
    arrays = [k for k, v in variables.items() if v.dtype.kind in 'iuf' and v.size > 1]
    if not arrays:
        raise RecordingError(f'{path} holds no numeric array (variables: '
                             f"{', '.join(variables) or 'none'})")
    default = next((i for i, k in enumerate(arrays) if k.endswith('_DE_time')), 0)
    if channel is not None and channel in variables and channel not in arrays:
        raise RecordingError(f'{path}: variable {channel!r} is not a numeric array')
    k = _pick(path, arrays, channel, default)
    name = arrays[k]
    data = _numeric(path, variables[name], f'variable {name!r}')
    scalars = {k: float(v.reshape(-1)[0]) for k, v in variables.items()
               if v.dtype.kind in 'iuf' and v.size == 1}
    rate_name = next((k for k in scalars if k.lower() in _RATE_NAMES), None)
    rate = scalars[rate_name] if rate_name else None
    rpm_name = next((k for k in scalars if k.upper().endswith('RPM')), None)
    shaft = (scalars[rpm_name] / 60.0, rpm_name) if rpm_name and scalars[rpm_name] > 0 else None
    return data, rate, f'variable {rate_name!r}' if rate_name else '', name, arrays, shaft
