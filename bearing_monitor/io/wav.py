"""WAV recordings: RIFF (little-endian), RIFX (big-endian) and RF64; PCM or IEEE float.

The header is parsed here rather than by :func:`scipy.io.wavfile.read`, whose
struct errors, zero divisions and silent short reads on a broken header are
the failures this module exists to turn into one line. Every field is checked
against the file's size and the limits before a sample is read:

* chunks (``fmt``, then ``data``; others are skipped, at most
  :data:`~bearing_monitor.io.limits.MAX_ENTRIES` of them) lie inside the file;
* 1 to :data:`~bearing_monitor.io.limits.MAX_CHANNELS` channels, a sample
  rate above 0, a block align that is a whole number of bytes per channel
  (1 to 8), bits per sample that fit it, a PCM byte rate equal to sample rate
  times block align, 32- or 64-bit floats;
* a data chunk that the file holds whole, of whole frames, of at most
  :data:`~bearing_monitor.io.limits.MAX_VALUES` samples.

Samples come out as :func:`scipy.io.wavfile.read` gives them, scaled as
before: integers to [-1, 1) (``x / 2**(8 * width - 1)``, 8-bit unsigned
centred on 128; 24-bit and other odd widths left-justified), floats as they
are. Units are ``'unknown'`` (a WAV file has none).
"""

from __future__ import annotations

import pathlib
import struct
from dataclasses import dataclass
from typing import BinaryIO

import numpy as np
import numpy.typing as npt

from bearing_monitor.errors import InputError
from bearing_monitor.io import limits
from bearing_monitor.io.contents import FileContents
from bearing_monitor.io.files import check_limit, open_regular, too_many, unreadable

__all__ = ['WavFormat', 'read_wav']

_PCM, _FLOAT, _EXTENSIBLE = 0x0001, 0x0003, 0xFFFE
# Tail of the KSDATAFORMAT_SUBTYPE GUIDs {XXXXXXXX-0000-0010-8000-00AA00389B71} (RFC 2361).
_GUID_TAIL = {'<': b'\x00\x00\x10\x00\x80\x00\x00\xaa\x00\x38\x9b\x71',
              '>': b'\x00\x00\x00\x10\x80\x00\x00\xaa\x00\x38\x9b\x71'}
_RF64_UNKNOWN = 0xFFFFFFFF


def _bad(path: pathlib.Path, problem: str) -> str:
    return unreadable(path, 'WAV', problem)


@dataclass(frozen=True)
class WavFormat:
    """The ``fmt`` chunk of a WAV file.

    Attributes
    ----------
    tag : int
        1 (PCM integers) or 3 (IEEE float), after WAVE_FORMAT_EXTENSIBLE.
    channels : int
        Interleaved channels.
    rate_hz : int
        Sample rate, Hz.
    block_align : int
        Bytes per frame (one sample of every channel).
    bits : int
        Significant bits per sample.
    order : str
        ``'<'`` (RIFF, RF64) or ``'>'`` (RIFX).
    """

    tag: int
    channels: int
    rate_hz: int
    block_align: int
    bits: int
    order: str

    @property
    def width(self) -> int:
        """Bytes per sample."""
        return self.block_align // self.channels


def _tag(path: pathlib.Path, body: bytes, order: str) -> int:
    """The format tag, looked through WAVE_FORMAT_EXTENSIBLE."""
    tag = int(struct.unpack(order + 'H', body[:2])[0])
    if tag == _EXTENSIBLE:
        if len(body) < 40 or struct.unpack(order + 'H', body[16:18])[0] < 22:
            msg = _bad(path, f'a WAVE_FORMAT_EXTENSIBLE fmt chunk of {len(body)} bytes lacks '
                             'its 22-byte extension')
            raise InputError(msg)
        guid = body[24:40]
        if guid[4:] != _GUID_TAIL[order]:
            msg = _bad(path, f'unknown WAVE_FORMAT_EXTENSIBLE sub-format {guid.hex()}')
            raise InputError(msg)
        tag = int(struct.unpack(order + 'I', guid[:4])[0])
    if tag not in (_PCM, _FLOAT):
        msg = _bad(path, f'sample format 0x{tag:04x} is not PCM (1) or IEEE float (3): '
                         'compressed WAV is not read')
        raise InputError(msg)
    return tag


def _check_layout(path: pathlib.Path, fmt: WavFormat) -> None:
    """Refuse sample widths and bit depths that do not describe real samples."""
    width = fmt.width
    if not 1 <= width <= 8:
        problem = f'{width}-byte samples (1 to 8 bytes are read)'
    elif not 1 <= fmt.bits <= 8 * width:
        problem = f'{fmt.bits} bits per sample in {width}-byte samples'
    elif fmt.tag == _PCM and fmt.bits <= 8 < 8 * width:
        problem = f'{fmt.bits}-bit (unsigned) samples in {width}-byte samples'
    elif fmt.tag == _FLOAT and (fmt.bits, width) not in ((32, 4), (64, 8)):
        problem = f'{fmt.bits}-bit floats in {width}-byte samples (32- or 64-bit floats only)'
    else:
        return
    msg = _bad(path, problem)
    raise InputError(msg)


def parse_fmt(path: pathlib.Path, body: bytes, order: str) -> WavFormat:
    """Parse and check a ``fmt`` chunk's body (``order``: ``'<'`` or ``'>'``).

    Raises
    ------
    InputError
        A chunk shorter than 16 bytes, a format that is not PCM or float,
        0 or more than :data:`~bearing_monitor.io.limits.MAX_CHANNELS`
        channels, a sample rate of 0, a block align that does not divide
        into the channels, bits that do not fit, a PCM byte rate that is not
        rate x block align.
    """
    if len(body) < 16:
        msg = _bad(path, f'a fmt chunk of {len(body)} bytes (16 at least)')
        raise InputError(msg)
    tag = _tag(path, body, order)
    _, channels, rate, byte_rate, align, bits = struct.unpack(order + 'HHIIHH', body[:16])
    if channels == 0:
        msg = _bad(path, '0 channels')
        raise InputError(msg)
    check_limit(path, channels, 'MAX_CHANNELS', f'{channels} channels')
    if rate == 0:
        msg = _bad(path, 'a sample rate of 0 Hz')
        raise InputError(msg)
    if align == 0 or align % channels:
        msg = _bad(path, f'a block align of {align} bytes does not divide into {channels} '
                         'channel(s)')
        raise InputError(msg)
    if tag == _PCM and byte_rate != rate * align:
        msg = _bad(path, f'a byte rate of {byte_rate} B/s is not sample rate x block align '
                         f'({rate} x {align})')
        raise InputError(msg)
    fmt = WavFormat(tag, channels, rate, align, bits, order)
    _check_layout(path, fmt)
    return fmt


def _riff(path: pathlib.Path, fh: BinaryIO, size: int) -> tuple[str, int | None]:
    """Byte order of the RIFF header, and the RF64 data size from its ds64 chunk."""
    head = fh.read(12)
    if len(head) < 12:
        msg = _bad(path, f'truncated header: {len(head)} bytes, a WAV file starts with a '
                         '12-byte RIFF header')
        raise InputError(msg)
    if head[:4] not in (b'RIFF', b'RIFX', b'RF64') or head[8:12] != b'WAVE':
        msg = _bad(path, f"starts with {head[:4]!r}...{head[8:12]!r}, not b'RIFF'...b'WAVE'")
        raise InputError(msg)
    order = '>' if head[:4] == b'RIFX' else '<'
    if head[:4] != b'RF64':
        return order, None
    ds64 = fh.read(36)
    ds64_size = int(struct.unpack('<I', ds64[4:8])[0]) if len(ds64) == 36 else 0
    if ds64[:4] != b'ds64' or not 24 <= ds64_size <= size - 20:
        msg = _bad(path, 'an RF64 file without a whole ds64 chunk')
        raise InputError(msg)
    fh.seek(20 + ds64_size + ds64_size % 2)
    return order, int(struct.unpack('<Q', ds64[16:24])[0])


def find_data(path: pathlib.Path, fh: BinaryIO, size: int) -> tuple[WavFormat, int]:
    """Walk the chunks up to ``data``; its format and size, the file positioned at its samples.

    Raises
    ------
    InputError
        A chunk running past the end of the file, no ``fmt`` chunk before
        the data, two of them, no ``data`` chunk, more than
        :data:`~bearing_monitor.io.limits.MAX_ENTRIES` chunks.
    """
    order, rf64_size = _riff(path, fh, size)
    fmt: WavFormat | None = None
    for _ in range(limits.MAX_ENTRIES):
        pos = fh.tell()
        head = fh.read(8)
        if len(head) < 8:
            what = 'fmt' if fmt is None else 'data'
            msg = _bad(path, f'no {what} chunk (the file ends at byte {size})')
            raise InputError(msg)
        cid, csize = head[:4], int(struct.unpack(order + 'I', head[4:])[0])
        if cid == b'data':
            if fmt is None:
                msg = _bad(path, 'a data chunk before the fmt chunk')
                raise InputError(msg)
            return fmt, rf64_size if rf64_size is not None and csize == _RF64_UNKNOWN else csize
        if pos + 8 + csize > size:
            msg = _bad(path, f'truncated: the {cid.decode("latin-1")!r} chunk at byte {pos} '
                             f'declares {csize} bytes, only {size - pos - 8} follow')
            raise InputError(msg)
        if cid == b'fmt ':
            if fmt is not None:
                msg = _bad(path, f'a second fmt chunk at byte {pos}')
                raise InputError(msg)
            fmt = parse_fmt(path, fh.read(min(csize, 64)), order)
        fh.seek(pos + 8 + csize + csize % 2)  # chunks are padded to an even size
    msg = too_many(path, 'MAX_ENTRIES', 'chunks before the data chunk')
    raise InputError(msg)


def decode(raw: bytes, fmt: WavFormat) -> npt.NDArray[np.float64]:
    """Interleaved samples as (channels, frames) float64, integers scaled to [-1, 1)."""
    width, order = fmt.width, fmt.order
    if fmt.tag == _FLOAT:
        flat = np.frombuffer(raw, dtype=f'{order}f{width}').astype(np.float64)
    elif width == 1:
        flat = (np.frombuffer(raw, dtype=np.uint8).astype(np.float64) - 128.0) / 128.0
    else:
        if width in (2, 4, 8):
            ints = np.frombuffer(raw, dtype=f'{order}i{width}')
        else:  # 3, 5, 6, 7 bytes: left-justify into int64, as scipy does into int32/int64
            padded = np.zeros((len(raw) // width, 8), dtype=np.uint8)
            cells = np.frombuffer(raw, dtype=np.uint8).reshape(-1, width)
            if order == '<':
                padded[:, 8 - width:] = cells
            else:
                padded[:, :width] = cells
            ints = padded.view(f'{order}i8').ravel()
            width = 8
        flat = ints.astype(np.float64) / float(2 ** (8 * width - 1))
    return np.ascontiguousarray(flat.reshape(-1, fmt.channels).T)


def read_wav(path: pathlib.Path) -> FileContents:
    """Read a WAV recording.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    FileContents
        Channels ``'0'``, ``'1'``, ...; ``fs_hz`` from the header; units
        ``'unknown'``.

    Raises
    ------
    InputError
        Any header that is truncated or inconsistent (see :func:`parse_fmt`,
        :func:`find_data`), a data chunk the file does not hold whole (the
        message says ``Reached EOF prematurely``), an empty data chunk, more
        than :data:`~bearing_monitor.io.limits.MAX_VALUES` samples.
    """
    with open_regular(path) as (fh, size):
        if size == 0:
            msg = _bad(path, 'empty file')
            raise InputError(msg)
        fmt, nbytes = find_data(path, fh, size)
        start = fh.tell()
        if nbytes > size - start:
            msg = _bad(path, f'Reached EOF prematurely: the data chunk declares {nbytes} bytes, '
                             f'the file holds {size - start} after its header')
            raise InputError(msg)
        if nbytes % fmt.block_align:
            msg = _bad(path, f'a data chunk of {nbytes} bytes is not a whole number of '
                             f'{fmt.block_align}-byte frames')
            raise InputError(msg)
        check_limit(path, nbytes // fmt.width, 'MAX_VALUES', f'{nbytes // fmt.width} samples')
        if nbytes == 0:
            msg = _bad(path, 'no samples: the data chunk is empty')
            raise InputError(msg)
        raw = fh.read(nbytes)
        if len(raw) != nbytes:  # the file shrank while it was read
            msg = _bad(path, f'Reached EOF prematurely after {len(raw)} of {nbytes} bytes')
            raise InputError(msg)
    names = tuple(str(i) for i in range(fmt.channels))
    return FileContents(data=decode(raw, fmt), channel_names=names, fs_hz=float(fmt.rate_hz),
                        units='unknown')
