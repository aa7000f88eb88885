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
Users' recordings: each format, written by the libraries users use, gives the bag's width.

A simulated bag is unpacked into one array and written as WAV (int16, int24, int32,
float32; several channels), CSV (with a time column, without a header), NPY (1-D and
samples x channels), NPZ and MAT (Case Western style); every one must estimate the
same width as the bag (within 1%), and every broken file must end the command with
one line and exit code 2.
"""

import json
import math
import subprocess
import wave

from conftest import executable, simulate_bag
import numpy as np
from numpy.testing import assert_allclose
import pytest
import scipy.io
from scipy.io import wavfile
from spall_estimator.cli.main import main
from spall_estimator.errors import RecordingError
from spall_estimator.transport import bags
from spall_estimator.transport.recordings import read_recording, STANDARD_GRAVITY

WIDTH = 0.002


@pytest.fixture(scope='module')
def signal(tmp_path_factory):
    """Give the bag, its samples [m/s^2], its rate [Hz] and its width estimate [m]."""
    root = tmp_path_factory.mktemp('rec')
    bag = simulate_bag(root / 'bag', WIDTH, 1.5)
    frames = [i for i in bags.BagReader(bag).items() if not isinstance(i, bags.SpeedSample)]
    x = np.concatenate([f.samples for f in frames])
    return {'root': root, 'bag': bag, 'x': x, 'fs': frames[0].sample_rate,
            'width': _estimate(['--bag', str(bag)])['width_m']}


def _estimate(extra, capsys=None):
    import contextlib
    import io
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(['estimate', *extra, '--json'])
    assert code == 0
    return json.loads(out.getvalue())


def _write_int24(path, counts, rate):
    # Python's wave module writes 24-bit PCM (scipy writes only 8/16/32/64)
    b = np.zeros((counts.size, 3), np.uint8)
    for k in range(3):
        b[:, k] = (counts >> (8 * k)) & 0xFF
    with wave.open(str(path), 'wb') as w:
        w.setnchannels(1)
        w.setsampwidth(3)
        w.setframerate(int(rate))
        w.writeframes(b.tobytes())


def _files(s):
    """Write the signal in every format; return (name, arguments) pairs."""
    root, x, fs = s['root'], s['x'], s['fs']
    full = float(1.05 * np.abs(x).max())
    out = []
    c16 = np.round(x / full * 32767).astype(np.int16)
    wavfile.write(root / 'i16.wav', int(fs), np.column_stack([c16 // 3, c16]))
    out.append(('wav int16, channel 1 of 2', ['--input', str(root / 'i16.wav'), '--channel',
                                              '1', '--scale', repr(full / 32767)]))
    _write_int24(root / 'i24.wav', np.round(x / full * (2 ** 23 - 1)).astype(np.int32), fs)
    out.append(('wav int24', ['--input', str(root / 'i24.wav'),
                              '--scale', repr(full / (2 ** 23 - 1))]))
    wavfile.write(root / 'i32.wav', int(fs), np.round(x / full * (2 ** 31 - 1)).astype(np.int32))
    out.append(('wav int32', ['--input', str(root / 'i32.wav'),
                              '--scale', repr(full / (2 ** 31 - 1))]))
    wavfile.write(root / 'f32.wav', int(fs), (x / STANDARD_GRAVITY).astype(np.float32))
    out.append(('wav float32 in g', ['--input', str(root / 'f32.wav'), '--units', 'g']))
    t = np.arange(x.size) / fs
    np.savetxt(root / 'timed.csv', np.column_stack([t, x / STANDARD_GRAVITY, -x]),
               delimiter=',', header='time,accel_g,other', comments='', fmt='%.9g')
    out.append(('csv, time column, by name', ['--input', str(root / 'timed.csv'), '--channel',
                                              'accel_g', '--units', 'g']))
    np.savetxt(root / 'plain.txt', np.column_stack([-x, x * 1e3]), fmt='%.10g')
    out.append(('txt, no header, by index, mm/s^2', [
        '--input', str(root / 'plain.txt'), '--channel', '1', '--scale', '0.001',
        '--sample-rate', repr(float(fs))]))
    np.save(root / 'one.npy', x)
    out.append(('npy 1-D', ['--input', str(root / 'one.npy'), '--sample-rate', repr(float(fs))]))
    np.save(root / 'two.npy', np.column_stack([np.zeros_like(x), x]))
    out.append(('npy samples x channels', ['--input', str(root / 'two.npy'), '--channel', '1',
                                           '--sample-rate', repr(float(fs))]))
    np.savez(root / 'arrays.npz', accel=x, other=-x)
    out.append(('npz by name', ['--input', str(root / 'arrays.npz'), '--channel', 'accel',
                                '--sample-rate', repr(float(fs))]))
    scipy.io.savemat(root / 'X100.mat', {'X100_DE_time': x[:, None] / STANDARD_GRAVITY,
                                         'X100_FE_time': np.zeros((x.size, 1)),
                                         'X100RPM': np.array([[1200.0]])})
    out.append(('mat (Case Western style)', ['--input', str(root / 'X100.mat'), '--units', 'g',
                                             '--sample-rate', repr(float(fs))]))
    return out


def test_every_format_gives_the_width_of_the_bag(signal):
    assert_allclose(signal['width'], WIDTH, rtol=0.01)
    for name, arguments in _files(signal):
        got = _estimate(arguments)
        assert got['width_m'] is not None, name
        assert_allclose(got['width_m'], signal['width'], rtol=0.01, err_msg=name)
        assert got['sample_rate_hz'] == signal['fs'], name
        assert got['source']['file'] == arguments[1], name


def test_reader_undoes_the_formats_exactly(signal):
    # the samples themselves, not only the width: counts of the file's own depth
    x, root = signal['x'], signal['root']
    _files(signal)
    full = float(1.05 * np.abs(x).max())
    r24 = read_recording(root / 'i24.wav', scale=full / (2 ** 23 - 1))
    assert r24.sample_rate == signal['fs'] and r24.rate_source == 'header'
    assert_allclose(r24.samples, x, atol=full / 2 ** 23)
    csv = read_recording(root / 'timed.csv', channel='accel_g', units='g')
    assert csv.rate_source == "time column 'time'"
    assert_allclose(csv.sample_rate, signal['fs'], rtol=1e-6)
    assert_allclose(csv.samples, x, rtol=1e-8, atol=1e-12)
    mat = read_recording(root / 'X100.mat', units='g', sample_rate=signal['fs'])
    assert mat.channel == 'X100_DE_time' and mat.shaft_hz == 20.0
    assert mat.shaft_source == 'X100RPM'
    assert_allclose(mat.samples, x, rtol=1e-12)


def test_import_writes_a_bag_with_its_origin(signal, tmp_path):
    _files(signal)
    src = signal['root'] / 'i16.wav'
    full = float(1.05 * np.abs(signal['x']).max())
    out = tmp_path / 'imported'
    result = subprocess.run([str(executable('spall-estimator')), 'import', '--input', str(src),
                             '--out', str(out), '--channel', '1', '--scale', repr(full / 32767),
                             '--shaft-hz', '20.0', '--start-stamp', '100',
                             '--storage', 'sqlite3'],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    reader = bags.BagReader(out)
    assert reader.source['file'] == str(src) and reader.source['channel'] == '1'
    assert reader.source['units'] == 'm/s2'
    assert_allclose(reader.source['scale'], full / 32767, rtol=1e-12)
    items = list(reader.items())
    frames = [i for i in items if not isinstance(i, bags.SpeedSample)]
    speeds = [i for i in items if isinstance(i, bags.SpeedSample)]
    n = signal['x'].size
    assert [len(f.samples) for f in frames] == [1024] * (n // 1024) + [n % 1024] * (n % 1024 > 0)
    assert [f.seq for f in frames] == list(range(len(frames)))
    assert_allclose(frames[3].t0, 100.0 + 3 * 1024 / signal['fs'], rtol=1e-12)
    # ten speed samples a second of signal, at the shaft speed given
    assert len(speeds) == math.ceil(n / signal['fs'] * 10)
    assert_allclose([s.shaft_hz for s in speeds], 20.0, rtol=1e-12)
    got = _estimate(['--bag', str(out)])
    assert got['speed_source'] == '/joint_states'
    assert_allclose(got['width_m'], signal['width'], rtol=0.01)


def _broken(root, x):
    wavfile.write(root / 'ok.wav', 51200, np.zeros(5000, np.int16))
    blob = (root / 'ok.wav').read_bytes()
    (root / 'cut.wav').write_bytes(blob[:len(blob) // 2])
    (root / 'empty.csv').write_text('')
    (root / 'words.csv').write_text('time,a\n0,1.0\n1e-5,abc\n')
    (root / 'cut.csv').write_text('time,a\n0,1.0\n1e-5,2.0\n2e-5')
    (root / 'gaps.csv').write_text('time,a\n0,1\n1e-5,2\n2e-5,3\n5e-5,4\n6e-5,5\n')
    np.save(root / 'full.npy', x[:20000])
    blob = (root / 'full.npy').read_bytes()
    (root / 'cut.npy').write_bytes(blob[:len(blob) // 2])
    scipy.io.savemat(root / 'full.mat', {'X1_DE_time': x[:20000, None]})
    blob = (root / 'full.mat').read_bytes()
    (root / 'cut.mat').write_bytes(blob[:len(blob) // 2])
    (root / 'text.npy').write_text('not numpy')
    np.save(root / 'nan.npy', np.array([0.0, 1.0, np.nan, 2.0]))
    return [
        (['--input', str(root / 'missing.wav')], 'does not exist'),
        (['--input', str(root / 'empty.csv')], 'is empty'),
        (['--input', str(root / 'cut.wav')], 'is truncated'),
        (['--input', str(root / 'words.csv')], "line 3: 'abc' is not a number"),
        (['--input', str(root / 'cut.csv')], 'may be truncated'),
        (['--input', str(root / 'gaps.csv')], 'not evenly spaced'),
        (['--input', str(root / 'cut.npy'), '--sample-rate', '5e4'], 'truncated'),
        (['--input', str(root / 'text.npy'), '--sample-rate', '5e4'], 'not a numpy file'),
        (['--input', str(root / 'nan.npy'), '--sample-rate', '5e4'],
         'non-finite values .NaN or inf., the first at sample 2'),
        (['--input', str(root / 'cut.mat'), '--sample-rate', '5e4'], 'not a readable MAT'),
        (['--input', str(root / 'full.mat')], 'gives no sample rate: pass --sample-rate'),
        (['--input', str(root / 'full.npy')], 'gives no sample rate'),
        (['--input', str(root / 'full.mat'), '--sample-rate', '5e4', '--channel',
          'X1_FE_time'], "no channel 'X1_FE_time' .channels: X1_DE_time."),
        (['--input', str(root / 'ok.wav'), '--channel', '2'], 'has no channel 2: it has 1'),
        (['--input', str(root / 'full.npy'), '--format', 'wav'], 'not a readable WAV'),
        (['--input', str(root / 'ok.flac')], 'cannot tell the format'),
    ]


def test_broken_recordings_end_with_one_line_and_exit_2(signal, tmp_path, capsys):
    for arguments, message in _broken(tmp_path, signal['x']):
        assert main(['estimate', *arguments]) == 2, arguments
        err = capsys.readouterr().err
        assert len(err.strip().splitlines()) == 1, err
        assert err.startswith('spall-estimator estimate: error: '), err
        import re
        assert re.search(message, err), (message, err)
    # the installed command too, and import alike: no traceback, exit code 2
    for command in ('estimate', 'import'):
        extra = ['--out', str(tmp_path / 'never')] if command == 'import' else []
        result = subprocess.run([str(executable('spall-estimator')), command, '--input',
                                 str(tmp_path / 'cut.wav'), *extra],
                                capture_output=True, text=True, timeout=120)
        assert result.returncode == 2 and 'Traceback' not in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / 'never').exists()


def test_bad_options_are_refused():
    with pytest.raises(RecordingError, match='unknown units'):
        read_recording('x.wav', units='mm/s2')
    with pytest.raises(RecordingError, match='scale must be a finite non-zero'):
        read_recording('x.wav', scale=0.0)
    with pytest.raises(RecordingError, match="unknown format 'flac'"):
        read_recording('x.wav', fmt='flac')
