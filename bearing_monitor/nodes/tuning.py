"""Process tuning for low-latency nodes: gc freeze, heap retention, CPU wake-up latency.

:func:`keep_heap` (before the nodes are made) and :func:`freeze_startup_objects`
(once they exist) are what every node process (``spin_nodes``, ``demo``) calls at
start-up; docs/nodes.md gives the measurements behind each setting.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import struct
from dataclasses import dataclass

from bearing_monitor.core.config import param, validate
from bearing_monitor.errors import ConfigError

__all__ = ['CPU_LATENCY_DEVICE', 'PROCESS_WAKE_REQUEST', 'ProcessSettings', 'WakeLatencyRequest',
           'freeze_startup_objects', 'keep_heap']


@dataclass(frozen=True)
class ProcessSettings:
    """Settings every node has.

    Parameters
    ----------
    cpu_wake_latency_us : int
        Hold a PM QoS request (/dev/cpu_dma_latency) keeping CPUs out of idle
        states slower to leave than this, us; -1 leaves the system as it is.
        Lowers the latency tail after idle periods at the cost of power.
    """

    cpu_wake_latency_us: int = param(-1, lo=-1, hi=2**31 - 1, read_only=True)

    def __post_init__(self) -> None:
        validate(self)


def freeze_startup_objects() -> int:
    """Move every object alive now (modules, nodes) out of the garbage collector's reach.

    A node process holds some 80 000 gc-tracked objects after its imports
    (rclpy, numpy, scipy, numba). Python's full (generation 2) collection
    walks all of them: 45-170 ms per collection on the development VM, which
    is a window's whole latency budget, at an unpredictable moment.
    ``gc.freeze()`` after start-up leaves the collector only the objects
    created since: a full collection then takes under 1 ms. Objects are
    still freed by reference counting; only cycles among the frozen ones
    are never collected, and start-up objects live for the process anyway.

    Returns
    -------
    int
        Number of objects frozen (``gc.get_freeze_count()``).
    """
    gc.collect()
    gc.freeze()
    return gc.get_freeze_count()


#: glibc mallopt parameters (malloc.h).
_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def keep_heap() -> bool:
    """Keep freed memory in the process heap instead of returning it to the kernel.

    An analysis window allocates a few MB of numpy arrays and frees them.
    glibc serves blocks that size with mmap and unmaps them on free, so the
    next window page-faults every page back in: about 1500 faults and
    several ms per window on a virtual machine. Raising the mmap and trim
    thresholds (32 MB and 256 MB) makes the heap keep those pages: 0 faults
    in steady state. Heap growth is bounded by the largest window. A no-op
    returning False where the C library is not glibc.
    """
    name = ctypes.util.find_library('c')
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError, TypeError):
        return False
    return bool(mallopt(_M_MMAP_THRESHOLD, 32 * 1024 * 1024)
                and mallopt(_M_TRIM_THRESHOLD, 256 * 1024 * 1024))


#: Linux PM QoS interface (kernel Documentation/power/pm_qos_interface.rst): while a
#: process holds it open with a value written, no CPU enters an idle state slower to
#: leave than that many microseconds.
CPU_LATENCY_DEVICE = '/dev/cpu_dma_latency'


class WakeLatencyRequest:
    """A PM QoS CPU wake-up latency request: lives as long as its open file.

    A node that sleeps between analysis windows wakes up slowly when its CPU
    has gone to a deep idle state: on the development VM (haltpoll idle,
    the vCPU halts and the host has to schedule it again) one window's
    analysis took p50 12 / p99 64 ms after 0.5 s of idle against 8.2 / 28 ms
    with the idle CPUs kept polling by a request of 0 us. cyclictest holds
    the same request while it measures (tuned's latency-performance profile
    makes a similar one); it costs power (idle CPUs stay awake), not CPU
    time of this process.

    The kernel keeps one request per open file; a process needs only one,
    so the nodes of a process share :data:`PROCESS_WAKE_REQUEST`: a second,
    lower request lowers it (on the file first opened), a higher one is
    ignored.

    Parameters
    ----------
    device : str
        The PM QoS device (:data:`CPU_LATENCY_DEVICE`; tests pass a file).
    """

    def __init__(self, device: str = CPU_LATENCY_DEVICE) -> None:
        self.device = device
        self._fd: int | None = None
        self._us: int | None = None

    @property
    def held_us(self) -> int | None:
        """The latency held, us (None: no request)."""
        return self._us

    def hold(self, us: int) -> str:
        """Keep every CPU out of idle states that take longer than ``us`` to leave.

        Returns
        -------
        str
            ``''`` when the request is held, else why it is not (the device is
            missing or not writable: it needs root or write access to it).

        Raises
        ------
        ConfigError
            ``us`` is negative or not an integer.
        """
        if isinstance(us, bool) or not isinstance(us, int) or not 0 <= us < 2**31:
            msg = f'cpu wake-up latency must be an integer in [0, 2147483647] us (got {us!r})'
            raise ConfigError(msg)
        if self._us is not None and self._us <= us:
            return ''
        fd = self._fd
        if fd is None:
            try:
                fd = os.open(self.device, os.O_WRONLY)
            except OSError as exc:
                return f'{self.device}: {exc.strerror or exc}'
        try:
            os.write(fd, struct.pack('=i', us))
        except OSError as exc:
            if self._fd is None:
                os.close(fd)
            return f'{self.device}: {exc.strerror or exc}'
        self._fd, self._us = fd, us
        return ''

    def release(self) -> None:
        """Drop the request (closing the file ends it)."""
        if self._fd is not None:
            fd, self._fd, self._us = self._fd, None, None
            os.close(fd)

    def describe(self, requested_us: int, refusal: str) -> str:
        """The diagnostics text: what this node asked for and what the process holds."""
        held = self._us
        if requested_us < 0:
            return 'not requested' if held is None else \
                f'not requested (this process holds {held} us)'
        if refusal and held is None:
            return f'{requested_us} us not applied: {refusal}'
        return f'{requested_us} us held' if held == requested_us else \
            f'{requested_us} us requested, {held} us held'


#: The request of this process (the kernel's request is per open file, so per process).
PROCESS_WAKE_REQUEST = WakeLatencyRequest()
