"""Opening recording files safely, and the one-line messages about them.

Every reader opens its file through :func:`open_regular`, which refuses
anything but a regular file of at most :data:`~bearing_monitor.io.limits.MAX_FILE_BYTES`
without ever blocking: a FIFO opened for reading waits for a writer, and a
character device such as ``/dev/zero`` never ends, so the type is checked
with :func:`os.stat` first and the file is opened with ``O_NONBLOCK`` (a FIFO
swapped in between the two is then caught by :func:`os.fstat` on the open
descriptor rather than waited on).

The messages every reader gives take one form each: :func:`unreadable` for a
damaged file, :func:`check_limit` and :func:`too_many` for a count over one
of the :mod:`~bearing_monitor.io.limits`.
"""

from __future__ import annotations

import errno
import os
import pathlib
import stat
from collections.abc import Iterator
from contextlib import contextmanager
from typing import BinaryIO

from bearing_monitor.errors import InputError
from bearing_monitor.io import limits

__all__ = ['check_limit', 'file_kind', 'one_line', 'open_regular', 'shown', 'stat_path',
           'too_many', 'unreadable']

#: Longest foreign exception text quoted in a message, characters.
_QUOTE_CHARS = 200


def shown(path: str | os.PathLike[str]) -> str:
    """``path`` as printed in a message: as is, or quoted when it holds control characters.

    A file name may contain a newline, which would split the one-line
    message in two; :func:`repr` keeps it on one line.
    """
    text = os.fspath(path)
    return text if text.isprintable() else repr(text)


def one_line(exc: BaseException | str) -> str:
    """A foreign exception's text on one line, control characters escaped, cut to 200."""
    text = ' '.join(str(exc).split()) or type(exc).__name__
    text = ''.join(c if c.isprintable() else repr(c)[1:-1] for c in text)
    return text if len(text) <= _QUOTE_CHARS else text[:_QUOTE_CHARS - 3] + '...'


def unreadable(path: pathlib.Path, kind: str, problem: str) -> str:
    """The message of a damaged ``kind`` file (``'WAV'``, ``'NumPy'``, ``'MATLAB'``).

    >>> unreadable(pathlib.Path('a.wav'), 'WAV', '0 channels')
    'a.wav: not a readable WAV file (0 channels)'
    """
    return f'{shown(path)}: not a readable {kind} file ({problem})'


def check_limit(path: pathlib.Path, value: int, name: str, what: str) -> None:
    """Refuse ``value`` when it exceeds ``limits.<name>`` (looked up now).

    ``what`` is the value as the message says it: ``check_limit(Path('a.npy'),
    300, 'MAX_CHANNELS', '300 channels')`` raises ``InputError('a.npy: 300
    channels, more than the 256 accepted (bearing_monitor.io.limits.MAX_CHANNELS)')``.
    """
    limit = getattr(limits, name)
    if value > limit:
        msg = (f'{shown(path)}: {what}, more than the {limit} accepted '
               f'(bearing_monitor.io.limits.{name})')
        raise InputError(msg)


def too_many(path: pathlib.Path, name: str, what: str) -> str:
    """The message of a file holding more ``what`` than ``limits.<name>`` (looked up now).

    >>> too_many(pathlib.Path('a.mat'), 'MAX_ENTRIES', 'variables')
    'a.mat: more than 1024 variables (bearing_monitor.io.limits.MAX_ENTRIES)'
    """
    return (f'{shown(path)}: more than {getattr(limits, name)} {what} '
            f'(bearing_monitor.io.limits.{name})')


def file_kind(mode: int) -> str:
    """What a non-regular file is, for ``'not a regular file (a FIFO)'``."""
    kinds = ((stat.S_ISDIR, 'a directory'), (stat.S_ISFIFO, 'a FIFO'),
             (stat.S_ISCHR, 'a character device'), (stat.S_ISBLK, 'a block device'),
             (stat.S_ISSOCK, 'a socket'))
    return next((name for test, name in kinds if test(mode)), 'a special file')


def _os_problem(path: pathlib.Path, exc: OSError) -> str:
    """The message for an :class:`OSError` met while looking a path up or opening it."""
    if exc.errno == errno.ENOENT:
        try:
            os.lstat(path)
        except OSError:
            return f'{shown(path)}: no such file'
        return f'{shown(path)}: no such file (a broken symbolic link)'
    known = {errno.ELOOP: 'a symbolic link loop', errno.EACCES: 'permission denied',
             errno.EPERM: 'permission denied', errno.ENAMETOOLONG: 'file name too long',
             errno.ENOTDIR: 'no such file (a parent is not a directory)'}
    problem = known.get(exc.errno or 0, f'cannot be opened ({one_line(exc.strerror or exc)})')
    return f'{shown(path)}: {problem}'


def stat_path(path: pathlib.Path) -> os.stat_result:
    """``os.stat(path)`` (following symbolic links), or InputError saying why not.

    Raises
    ------
    InputError
        No such file, a broken symbolic link, a symbolic link loop, no
        permission, a name too long or holding a NUL character.
    """
    try:
        return os.stat(path)
    except OSError as exc:
        msg = _os_problem(path, exc)
        raise InputError(msg) from None
    except ValueError:  # an embedded NUL character
        msg = f'{shown(path)}: not a valid file name (it holds a NUL character)'
        raise InputError(msg) from None


def _check_regular(path: pathlib.Path, st: os.stat_result) -> None:
    if not stat.S_ISREG(st.st_mode):
        msg = f'{shown(path)}: not a regular file ({file_kind(st.st_mode)})'
        raise InputError(msg)
    check_limit(path, st.st_size, 'MAX_FILE_BYTES', f'{st.st_size} bytes')


@contextmanager
def open_regular(path: pathlib.Path) -> Iterator[tuple[BinaryIO, int]]:
    """Open a regular file for binary reading, without blocking; yield it and its size.

    Parameters
    ----------
    path : Path
        The file.

    Yields
    ------
    fh : BinaryIO
        The open file (closed on exit).
    size : int
        Its size, bytes, from :func:`os.fstat` of the open descriptor.

    Raises
    ------
    InputError
        Not a regular file (FIFO, device, socket, directory), larger than
        :data:`~bearing_monitor.io.limits.MAX_FILE_BYTES`, not openable, or an
        :class:`OSError` while reading it (a read error of the disk).
    """
    _check_regular(path, stat_path(path))
    flags = os.O_RDONLY | getattr(os, 'O_NONBLOCK', 0) | getattr(os, 'O_NOCTTY', 0) \
        | getattr(os, 'O_CLOEXEC', 0) | getattr(os, 'O_BINARY', 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        msg = _os_problem(path, exc)
        raise InputError(msg) from None
    try:
        st = os.fstat(fd)
        _check_regular(path, st)
        fh = os.fdopen(fd, 'rb')
    except BaseException:
        os.close(fd)
        raise
    with fh:
        try:
            yield fh, st.st_size
        except OSError as exc:
            msg = f'{shown(path)}: read error ({one_line(exc.strerror or exc)})'
            raise InputError(msg) from None
