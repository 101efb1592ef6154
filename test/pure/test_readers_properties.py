"""Properties of the file readers, checked with hypothesis over generated files.

* Hostile bytes (random, random after a format's magic, truncations of a valid
  file at every offset class, bit flips, headers with absurd fields) give an
  :class:`InputError` of one line starting with the path, or a recording
  that respects the limits; never another exception, and no warning (the
  module turns warnings into errors).
* A header that claims more than the file holds, or more than the limits, is
  refused before anything of that size is allocated: tracemalloc (which
  sees numpy's and Python's allocations) must peak under :data:`PEAK_BYTES`
  while a 1 kB file claiming up to exabytes is read.
* A valid file written by numpy, scipy or by hand reads back equal.

Examples are fixed and bounded: every test uses :data:`READERS`
(``derandomize=True``, so the examples depend only on the test's source,
no example database, no deadline), which keeps the module to about 20 s.
"""

from __future__ import annotations

import io
import math
import pathlib
import struct
import tracemalloc
import zipfile

import numpy as np
import pytest
import scipy.io
import scipy.io.wavfile
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from bearing_monitor.core.diagnosis.recording import Recording
from bearing_monitor.errors import InputError
from bearing_monitor.io import limits
from bearing_monitor.io.recording import load_recording

pytestmark = [pytest.mark.timeout(120), pytest.mark.filterwarnings('error')]

#: Examples per property, and the fixed, database-free settings every test uses.
EXAMPLES = 250
READERS = settings(max_examples=EXAMPLES, derandomize=True, deadline=None, database=None,
                   suppress_health_check=[HealthCheck.too_slow])
#: Largest traced allocation while a small hostile file is read, bytes.
PEAK_BYTES = 8 * 1024 ** 2

RNG = np.random.default_rng(3)
SIGNAL = RNG.standard_normal((2, 400))


@pytest.fixture(scope='module')
def work(tmp_path_factory: pytest.TempPathFactory) -> pathlib.Path:
    """One folder for the whole module (hypothesis reruns a test body many times)."""
    return tmp_path_factory.mktemp('readers')


def attempt(path: pathlib.Path, **options: object) -> tuple[Recording | None, str]:
    """``load_recording`` that allows only InputError: (recording, '') or (None, message)."""
    try:
        rec = load_recording(path, **options)  # type: ignore[arg-type]
    except InputError as exc:
        text = str(exc)
        assert text.startswith(f'{path}: ') and '\n' not in text, text
        return None, text
    c, n = rec.data.shape
    assert rec.data.dtype == np.float64 and rec.data.flags.c_contiguous
    assert 1 <= c <= limits.MAX_CHANNELS and n >= 2 and c * n <= limits.MAX_VALUES
    assert len(rec.channel_names) == c and rec.fs_hz > 0
    return rec, ''


def write(work: pathlib.Path, name: str, blob: bytes) -> pathlib.Path:
    path = work / name
    path.write_bytes(blob)
    return path


def traced_attempt(path: pathlib.Path, **options: object) -> tuple[Recording | None, str, int]:
    """:func:`attempt` under tracemalloc: also the peak of traced memory, bytes."""
    tracemalloc.start()
    try:
        rec, text = attempt(path, **options)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return rec, text, peak


# -------------------------------------------------------------- valid files
def wav_file(*, channels: int = 2, rate: int = 12000, byte_rate: int | None = None,
             align: int | None = None, bits: int = 16, tag: int = 1,
             data_size: int | None = None, payload: bytes = b'', form: bytes = b'RIFF') -> bytes:
    """A WAV file with every header field given (consistent where left out)."""
    order = '>' if form == b'RIFX' else '<'
    align = channels * ((bits + 7) // 8) % 2 ** 16 if align is None else align
    byte_rate = rate * align % 2 ** 32 if byte_rate is None else byte_rate
    fmt = struct.pack(order + 'HHIIHH', tag, channels, rate, byte_rate, align, bits)
    size = len(payload) if data_size is None else data_size
    body = (b'fmt ' + struct.pack(order + 'I', 16) + fmt + b'data'
            + struct.pack(order + 'I', size) + payload)
    return form + struct.pack(order + 'I', 4 + len(body)) + b'WAVE' + body


def npy_file(shape: tuple[int, ...], descr: str, data: bytes) -> bytes:
    text = f"{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}".encode()
    text += b' ' * (63 - (len(text) + 10) % 64) + b'\n'
    return b'\x93NUMPY\x01\x00' + struct.pack('<H', len(text)) + text + data


def zipped(members: dict[str, bytes], compression: int = zipfile.ZIP_STORED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, 'w', compression=compression) as zf:
        for name, blob in members.items():
            zf.writestr(name, blob)
    return buf.getvalue()


def saved(write_to, *args: object, **kwargs: object) -> bytes:
    buf = io.BytesIO()
    write_to(buf, *args, **kwargs)
    return buf.getvalue()


def mat_head(version: int = 0x0100) -> bytes:
    text = b'MATLAB 5.0 MAT-file, hypothesis'
    return text + b' ' * (116 - len(text)) + bytes(8) + struct.pack('<H', version) + b'IM'


VALID = {
    'csv': ('x.csv', ('a,b\n' + ''.join(f'{a!r},{b!r}\n' for a, b in SIGNAL.T.tolist())).encode()),
    'wav': ('x.wav', saved(scipy.io.wavfile.write, 8000, (SIGNAL.T * 3000).astype(np.int16))),
    'npy': ('x.npy', saved(np.save, SIGNAL)),
    'npz': ('x.npz', saved(np.savez_compressed, data=SIGNAL, fs_hz=8000.0, rpm=1500.0,
                           units='g', channel_names=np.array(['p', 'q']))),
    'npz_stored': ('x.npz', saved(np.savez, p=SIGNAL[0], q=SIGNAL[1], fs_hz=8000.0)),
    'mat': ('x.mat', saved(scipy.io.savemat, {'X7_DE_time': SIGNAL[0][:, None],
                                              'X7_FE_time': SIGNAL[1][:, None], 'X7RPM': 1750})),
    'mat_compressed': ('x.mat', saved(scipy.io.savemat, {'X7_DE_time': SIGNAL[0][:, None],
                                                         'X7RPM': 1750}, do_compression=True)),
}
#: Formats whose every proper prefix is broken (no valid shorter file exists).
WHOLE_ONLY = ('wav', 'npy', 'npz', 'npz_stored')
EXTENSIONS = ('.csv', '.txt', '', '.wav', '.npy', '.npz', '.mat')
MAGIC = [('.wav', b'RIFF\x24\x00\x00\x00WAVEfmt '), ('.wav', b'RIFX\x00\x00\x00\x24WAVEfmt '),
         ('.wav', b'RF64\xff\xff\xff\xffWAVEds64'), ('.npy', b'\x93NUMPY\x01\x00'),
         ('.npy', b'\x93NUMPY\x02\x00'), ('.npz', b'PK\x03\x04'), ('.mat', mat_head()),
         ('.mat', mat_head() + struct.pack('<II', 14, 200)), ('.csv', b'a,b\n1,2\n')]


# ------------------------------------------------------------ hostile bytes
@READERS
@given(ext=st.sampled_from(EXTENSIONS), blob=st.binary(max_size=2048))
def test_random_bytes_give_one_line_or_a_recording(work, ext, blob):
    attempt(write(work, f'random{ext}', blob), fs_hz=1000.0)


@READERS
@given(magic=st.sampled_from(MAGIC), blob=st.binary(max_size=2048))
def test_random_bytes_after_a_formats_magic_give_one_line_or_a_recording(work, magic, blob):
    ext, head = magic
    _, _, peak = traced_attempt(write(work, f'magic{ext}', head + blob), fs_hz=1000.0)
    assert peak < PEAK_BYTES


def _offsets(size: int) -> st.SearchStrategy[int]:
    """Cut points: in the headers, anywhere, and at the formats' structural boundaries."""
    marks = [m for m in (1, 4, 8, 10, 12, 36, 44, 128, 136, size // 2, size - 22, size - 8,
                         size - 1) if 0 <= m < size]
    return st.one_of(st.integers(0, 160), st.integers(0, size - 1), st.sampled_from(marks))


@READERS
@given(kind=st.sampled_from(sorted(VALID)), data=st.data())
def test_a_truncated_file_is_refused_or_reads_a_prefix(work, kind, data):
    name, good = VALID[kind]
    cut = data.draw(_offsets(len(good)).filter(lambda n: n < len(good)), label='cut')
    rec, _ = attempt(write(work, f'cut_{name}', good[:cut]), fs_hz=8000.0)
    whole = load_recording(write(work, f'whole_{name}', good), fs_hz=8000.0)
    if kind in WHOLE_ONLY:
        assert rec is None
    elif rec is not None and kind == 'csv':  # whole lines kept; the last may be cut short
        n = rec.data.shape[1]
        np.testing.assert_array_equal(rec.data[:, :n - 1], whole.data[:, :n - 1])
    elif rec is not None:  # a .mat cut between its variables: those before the cut
        np.testing.assert_array_equal(rec.data, whole.data)


@READERS
@given(kind=st.sampled_from(sorted(VALID)),
       flips=st.lists(st.tuples(st.integers(0, 2 ** 32), st.integers(0, 7)), min_size=1,
                      max_size=6))
def test_bit_flips_give_one_line_or_a_recording(work, kind, flips):
    name, good = VALID[kind]
    blob = bytearray(good)
    for at, bit in flips:
        blob[at % len(blob)] ^= 1 << bit
    _, _, peak = traced_attempt(write(work, f'flip_{name}', bytes(blob)), fs_hz=8000.0)
    assert peak < PEAK_BYTES


# ----------------------------------------------------------- absurd headers
def sane_or(usual: list[int], top: int) -> st.SearchStrategy[int]:
    """A usual value most of the time, else anything up to ``top``: few fields go wrong at once."""
    return st.sampled_from(usual) | st.sampled_from(usual) | st.integers(0, top)


@READERS
@given(channels=sane_or([1, 2, 3], 2 ** 16 - 1), rate=sane_or([8000, 44100], 2 ** 32 - 1),
       byte_rate=st.none() | st.integers(0, 2 ** 32 - 1),
       align=st.none() | st.none() | st.integers(0, 2 ** 16 - 1),
       bits=sane_or([8, 16, 24, 32], 2 ** 16 - 1), tag=st.sampled_from([1, 1, 3, 0, 2, 0xFFFE]),
       data_size=st.none() | st.integers(0, 2 ** 27) | st.integers(0, 2 ** 32 - 1),
       payload=st.binary(max_size=512), form=st.sampled_from([b'RIFF', b'RIFX']))
def test_wav_headers_with_absurd_fields(work, channels, rate, byte_rate, align, bits, tag,
                                        data_size, payload, form):
    """A data chunk declaring up to 4 GiB in a 1 kB file is refused before it is read."""
    path = write(work, 'absurd.wav', wav_file(channels=channels, rate=rate, byte_rate=byte_rate,
                                              align=align, bits=bits, tag=tag,
                                              data_size=data_size, payload=payload, form=form))
    rec, text, peak = traced_attempt(path)
    assert peak < PEAK_BYTES
    size = len(payload) if data_size is None else data_size
    if size > len(payload) or size == 0:
        assert rec is None, text
    if rec is not None:
        frame = channels * ((bits + 7) // 8) % 2 ** 16 if align is None else align
        assert rec.data.shape == (channels, size // frame) and rec.fs_hz == rate


DESCRS = ['<f8', '>f4', '<f2', '<i8', '>i2', '|u1', '|b1', '<c16', '|O', '<U3', '|V8', '<M8[s]']


@READERS
@given(shape=st.lists(st.integers(-2, 2 ** 62), max_size=3).map(tuple),
       descr=st.sampled_from(DESCRS), tail=st.integers(0, 640), archive=st.booleans())
def test_array_headers_claiming_anything_are_checked_before_allocation(work, shape, descr,
                                                                       tail, archive):
    """A 1 kB .npy (or .npz member) may declare exabytes: refused before any allocation."""
    blob = npy_file(shape, descr, bytes(tail))
    path = write(work, 'claims.npz' if archive else 'claims.npy',
                 zipped({'data.npy': blob}) if archive else blob)
    rec, text, peak = traced_attempt(path, fs_hz=1000.0)
    assert peak < PEAK_BYTES
    declared = math.prod(shape) * np.dtype(descr).itemsize
    if min(shape, default=0) < 0 or declared != tail or math.prod(shape) > limits.MAX_VALUES:
        assert rec is None
        assert 'negative dimension' in text or 'header declares' in text or 'objects' in text \
            or 'zero-byte' in text, text
    if rec is not None:
        assert rec.data.size == math.prod(shape)


MAT_TYPES = [0, 1, 2, 5, 6, 7, 9, 12, 13, 14, 15, 16, 99, 0x00040006]


@READERS
@given(elements=st.lists(st.tuples(st.sampled_from(MAT_TYPES), st.integers(0, 2 ** 32 - 1),
                                   st.binary(max_size=96)), min_size=1, max_size=5),
       nested=st.booleans())
def test_mat_elements_with_absurd_tags(work, elements, nested):
    """Tags that claim any size, inside a variable or at the top level of a v5 file."""
    body = b''.join(struct.pack('<II', t, n) + payload for t, n, payload in elements)
    if nested:
        body = struct.pack('<II', 14, len(body)) + body
    rec, _, peak = traced_attempt(write(work, 'tags.mat', mat_head() + body))
    assert peak < PEAK_BYTES
    assert rec is None  # no X<rec>_DE_time variable can come out of these


@READERS
@given(header=st.tuples(*[st.integers(-2 ** 31, 2 ** 31 - 1)] * 4),
       name=st.sampled_from([b'X1_DE_time\0', b'X1RPM\0', b'junk\0']),
       namlen=st.none() | st.integers(-2 ** 31, 2 ** 31 - 1), payload=st.binary(max_size=512))
def test_mat_v4_headers_with_absurd_fields(work, header, name, namlen, payload):
    mopt, rows, cols, imagf = header
    blob = struct.pack('<5i', mopt % 5000, rows, cols, imagf % 3,
                       len(name) if namlen is None else namlen) + name + payload
    _, _, peak = traced_attempt(write(work, 'v4.mat', blob))
    assert peak < PEAK_BYTES


@READERS
@given(lines=st.lists(st.text(alphabet='0123456789.,-+eEnaif#x \t\r', max_size=30),
                      max_size=40),
       ending=st.sampled_from(['\n', '\r\n', '\r']))
def test_text_of_number_like_lines_gives_one_line_or_a_recording(work, lines, ending):
    attempt(write(work, 'lines.txt', ending.join(lines).encode()), fs_hz=1000.0)


# ---------------------------------------------------------------- round trips
SAMPLES = st.tuples(st.integers(1, 4), st.integers(5, 60))
REAL_DTYPES = st.sampled_from(['<f8', '>f8', '<f4', '<i2', '>i4', '<i8', '|u1', '|b1'])


@READERS
@given(arr=hnp.arrays(REAL_DTYPES, SAMPLES), tall=st.booleans(), fortran=st.booleans())
def test_npy_round_trips(work, arr, tall, fortran):
    stored = arr.T if tall else arr
    path = work / 'round.npy'
    np.save(path, np.asfortranarray(stored) if fortran else stored)
    rec = load_recording(path, fs_hz=123.0)
    np.testing.assert_array_equal(rec.data, arr.astype(np.float64))
    assert rec.channel_names == tuple(str(i) for i in range(arr.shape[0]))
    assert (rec.fs_hz, rec.units, rec.shaft_hz) == (123.0, 'unknown', None)


NAMES = st.text(st.characters(categories=['L', 'N']), min_size=1, max_size=6)


@READERS
@given(arr=hnp.arrays('<f8', SAMPLES), fs=st.floats(1.0, 1e6), rpm=st.floats(1.0, 1e5),
       names=st.lists(NAMES, min_size=4, max_size=4, unique=True), compressed=st.booleans(),
       split=st.booleans())
def test_npz_round_trips(work, arr, fs, rpm, names, compressed, split):
    path = work / 'round.npz'
    save = np.savez_compressed if compressed else np.savez
    c = arr.shape[0]
    if split:  # one 1-D array per channel, named by its key (needs two samples at least)
        save(path, fs_hz=fs, rpm=rpm, **{f'k{n}': arr[i] for i, n in enumerate(names[:c])})
        # several arrays are named by their keys; one is just the samples, channel '0'
        expected = tuple(f'k{n}' for n in names[:c]) if c > 1 else ('0',)
    else:
        save(path, data=arr, fs_hz=fs, rpm=rpm, units='m/s^2',
             channel_names=np.array(names[:c]))
        expected = tuple(names[:c])
    rec = load_recording(path)
    np.testing.assert_array_equal(rec.data, arr)
    assert rec.channel_names == expected and rec.fs_hz == fs
    assert rec.shaft_hz == pytest.approx(rpm / 60.0)
    assert rec.units == ('unknown' if split else 'm/s^2')


WAV_DTYPES = st.sampled_from(['int16', 'int32', 'uint8', 'float32', 'float64'])


@READERS
@given(dtype=WAV_DTYPES, data=st.data(), rate=st.integers(1, 200000))
def test_wav_round_trips_scaled_to_one(work, dtype, data, rate):
    kind = np.dtype(dtype).kind
    elements = st.floats(-1.0, 1.0, width=8 * np.dtype(dtype).itemsize) if kind == 'f' else None
    arr = data.draw(hnp.arrays(dtype, st.tuples(st.integers(2, 60), st.integers(1, 4)),
                               elements=elements), label='frames x channels')
    path = work / 'round.wav'
    scipy.io.wavfile.write(path, rate, arr)
    rec = load_recording(path)
    if kind == 'u':
        expected = (arr.astype(np.float64) - 128.0) / 128.0
    elif kind == 'i':
        expected = arr.astype(np.float64) / 2.0 ** (8 * arr.itemsize - 1)
    else:
        expected = arr.astype(np.float64)
    np.testing.assert_array_equal(rec.data, expected.T)
    assert rec.fs_hz == rate and rec.units == 'unknown'
    assert rec.channel_names == tuple(str(i) for i in range(arr.shape[1]))


@READERS
@given(de=hnp.arrays('<f8', st.integers(2, 200), elements=st.floats(-1e3, 1e3)),
       rpm=st.integers(1, 60000), compress=st.booleans(), row=st.booleans(),
       fan_end=st.booleans(), record=st.integers(0, 999))
def test_cwru_mat_round_trips(work, de, rpm, compress, row, fan_end, record):
    variables = {f'X{record:03d}_DE_time': de, f'X{record:03d}RPM': np.array([[rpm]])}
    if fan_end:
        variables[f'X{record:03d}_FE_time'] = de[::-1].copy()
    path = work / 'round.mat'
    scipy.io.savemat(path, variables, do_compression=compress, oned_as='row' if row else 'column')
    rec = load_recording(path, channel='*')
    np.testing.assert_array_equal(rec.data, np.vstack([de, de[::-1]] if fan_end else [de]))
    assert rec.channel_names == (('DE', 'FE') if fan_end else ('DE',))
    assert (rec.fs_hz, rec.units, rec.shaft_hz) == (12000.0, 'g', rpm / 60.0)


@READERS
@given(arr=hnp.arrays('<f8', SAMPLES), sep=st.sampled_from([',', '\t', ' ', '  ']),
       header=st.booleans(), ending=st.sampled_from(['\n', '\r\n']), bom=st.booleans(),
       ext=st.sampled_from(['.csv', '.txt', '', '.39']))
def test_text_round_trips_including_nan_and_inf(work, arr, sep, header, ending, bom, ext):
    """Any float64, NaN and infinities included (they are passed through by design)."""
    names = [f'c{i}' for i in range(arr.shape[0])]
    lines = ([sep.join(names)] if header else []) + [
        sep.join(repr(float(v)) for v in row) for row in arr.T]
    path = work / f'round{ext}'
    path.write_bytes(('\ufeff' if bom else '').encode() + ending.join(lines).encode())
    rec = load_recording(path, fs_hz=10.0)
    np.testing.assert_array_equal(rec.data, arr)
    assert rec.channel_names == (tuple(names) if header
                                 else tuple(str(i) for i in range(arr.shape[0])))
