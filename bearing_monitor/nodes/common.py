"""Helpers shared by the three nodes: parameters from config dataclasses, diagnostics.

Every scalar field of a core config dataclass (``SimulatorConfig``,
``AnalysisConfig``, ...) becomes a ROS parameter of the same name, with the
description taken from the dataclass' numpydoc ``Parameters`` section, so the
dataclass stays the single validator: a parameter change is accepted only if
``dataclasses.replace(config, **changes)`` succeeds.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import struct
import sys
from typing import Any, Callable, Iterable, Mapping

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
import rclpy
from rclpy.exceptions import (InvalidParameterTypeException, InvalidParameterValueException,
                              ParameterException)
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node
from rclpy.parameter import Parameter
import yaml

from bearing_monitor.errors import ConfigError

#: Raised by ``rclpy.init`` for bad ``--ros-args`` (a params file that is missing or not
#: valid YAML) and by rcl calls made after the context was shut down.
RCLError = _rclpy.RCLError
#: What starting a node raises for bad arguments, parameters or params files:
#: ``main()`` prints :func:`startup_error_line` and exits 2 on these.
STARTUP_ERRORS = (ValueError, ParameterException, RCLError)

LEVEL_BYTES = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN,
               'ERROR': DiagnosticStatus.ERROR, 'STALE': DiagnosticStatus.STALE}
LEVEL_RANK = {'OK': 0, 'WARN': 1, 'ERROR': 2, 'STALE': 3}


def field_docs(cls: type) -> dict[str, str]:
    """``{field: one-line description}`` from a numpydoc ``Parameters`` section."""
    doc = cls.__doc__ or ''
    out: dict[str, str] = {}
    lines = doc.splitlines()
    for i, line in enumerate(lines):
        m = re.match(r'^\s*([a-z_][a-z0-9_]*(?:\s*,\s*[a-z_][a-z0-9_]*)*)\s*:\s*(.*)$', line)
        if not m:
            continue
        indent = len(line) - len(line.lstrip())
        text = []
        for nxt in lines[i + 1:]:
            if not nxt.strip() or len(nxt) - len(nxt.lstrip()) <= indent:
                break
            text.append(nxt.strip())
        desc = (' '.join(text) or m.group(2)).replace('``', '').strip()
        for name in m.group(1).split(','):
            out.setdefault(name.strip(), f'{desc} [{m.group(2).strip()}]' if text else desc)
    return out


def _descriptor(name: str, value: Any, description: str, *, read_only: bool,
                value_range: tuple[float, float] | None) -> ParameterDescriptor:
    d = ParameterDescriptor(name=name, description=description[:1000], read_only=read_only)
    if value_range is not None:
        lo, hi = value_range
        if isinstance(value, bool):
            pass
        elif isinstance(value, int):
            d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
        elif isinstance(value, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                         to_value=float(hi), step=0.0)]
    return d


def _overrides(node: Node) -> dict[str, Parameter]:
    # rclpy keeps the command-line and params-file values of a node here and offers no
    # public accessor; they are read (and int -> float coerced) before the declaration.
    return getattr(node, '_parameter_overrides', {})


def _coerce_override(node: Node, name: str, default: Any) -> None:
    """Let an integer literal (``-p shaft_speed_hz:=30``) set a double parameter."""
    param = _overrides(node).get(name)
    if param is None:
        return
    value = param.value
    if isinstance(default, float) and param.type_ == Parameter.Type.INTEGER:
        _overrides(node)[name] = Parameter(name, Parameter.Type.DOUBLE, float(value))
    elif (isinstance(default, list) and default and isinstance(default[0], float)
          and param.type_ == Parameter.Type.INTEGER_ARRAY):
        _overrides(node)[name] = Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                           [float(v) for v in value])


def declare(node: Node, name: str, default: Any, description: str, *, read_only: bool = False,
            value_range: tuple[float, float] | None = None) -> Any:
    """Declare one parameter with a descriptor; return its (possibly overridden) value.

    An integer given for a double parameter (or an integer array for a double array) is
    taken as the equal float.

    Raises
    ------
    ConfigError
        When the override (command line, params file) is out of ``value_range``, not a
        number, or of the wrong type; the message names parameter and value.
    """
    _coerce_override(node, name, default)
    try:
        node.declare_parameter(name, default, _descriptor(name, default, description,
                                                          read_only=read_only,
                                                          value_range=value_range))
    except InvalidParameterValueException as exc:
        got = _overrides(node)[name].value if name in _overrides(node) else default
        m = re.search(r'Reason: (.*): ' + re.escape(name) + '$', str(exc), re.S)
        reason = m.group(1) if m else str(exc)
        if value_range is not None and 'out of range' in reason:
            lo, hi = (int(v) if isinstance(default, int) else f'{v:g}' for v in value_range)
            msg = f'parameter {name} must be in [{lo}, {hi}] (got {_fmt(got)})'
        else:
            msg = f'parameter {name} rejected (got {_fmt(got)}): {reason}'
        raise ConfigError(msg) from None
    except InvalidParameterTypeException:
        got = _overrides(node)[name].value
        want = Parameter.Type.from_parameter_value(default).name.lower().replace('_', ' ')
        have = Parameter.Type.from_parameter_value(got).name.lower().replace('_', ' ')
        msg = f'parameter {name} must be of type {want} (got {got!r} of type {have})'
        raise ConfigError(msg) from None
    return node.get_parameter(name).value


def _param_value(value: Any) -> Any:
    if isinstance(value, tuple):
        return list(value)
    return value


def _field_value(template: Any, value: Any) -> Any:
    if isinstance(template, tuple):
        return tuple(value)
    if isinstance(template, float) and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    return value


def declarable_fields(cls: type) -> list[dataclasses.Field]:
    """Fields of a config dataclass that map to ROS parameters (typed, non-None defaults)."""
    out = []
    default_obj = cls()
    for f in dataclasses.fields(cls):
        v = getattr(default_obj, f.name)
        if isinstance(v, (bool, int, float, str)):
            out.append(f)
        elif isinstance(v, tuple) and v and all(isinstance(x, type(v[0])) for x in v) \
                and isinstance(v[0], (str, float, int)) and not isinstance(v[0], bool):
            out.append(f)
    return out


def declare_config(node: Node, cls: type, *, read_only: Iterable[str] = (),
                   ranges: Mapping[str, tuple[float, float]] | None = None,
                   defaults: Mapping[str, Any] | None = None) -> Any:
    """Declare a parameter per scalar field of ``cls``; return the validated instance.

    Raises
    ------
    ValueError
        When the parameter values (command line, params file) do not make a
        valid config; the node cannot start with it.
    """
    ranges = dict(ranges or {})
    docs = field_docs(cls)
    ro = set(read_only)
    base = cls(**dict(defaults or {}))
    values = {}
    for f in declarable_fields(cls):
        default = getattr(base, f.name)
        desc = docs.get(f.name, f.name)
        value = declare(node, f.name, _param_value(default), desc, read_only=f.name in ro,
                        value_range=ranges.get(f.name))
        values[f.name] = _field_value(default, value)
    return dataclasses.replace(base, **values)


def config_from_changes(config: Any, params: Iterable[Parameter]) -> tuple[Any, list[Parameter]]:
    """Apply parameter changes that belong to ``config``; return (new config, the others).

    Raises
    ------
    ValueError
        From the dataclass validation (message names field and value).
    """
    names = {f.name for f in dataclasses.fields(config)}
    changes, rest = {}, []
    for p in params:
        if p.name in names:
            changes[p.name] = _field_value(getattr(config, p.name), p.value)
        else:
            rest.append(p)
    if not changes:
        return config, rest
    return dataclasses.replace(config, **changes), rest


def rejected(reason: str) -> SetParametersResult:
    """A refused parameter change with its reason."""
    return SetParametersResult(successful=False, reason=reason)


def accepted() -> SetParametersResult:
    """An accepted parameter change."""
    return SetParametersResult(successful=True)


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return 'nan' if math.isnan(value) else f'{value:.6g}'
    if isinstance(value, (list, tuple)):
        return ','.join(_fmt(v) for v in value)
    return str(value)


def make_status(name: str, hardware_id: str, level: str, message: str,
                values: Mapping[str, Any]) -> DiagnosticStatus:
    """A ``DiagnosticStatus`` with string key/values."""
    return DiagnosticStatus(level=LEVEL_BYTES[level], name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=_fmt(v))
                                    for k, v in values.items()])


def ros_init(args: list[str] | None = None) -> None:
    """``rclpy.init(args=args)`` after checking each ``--params-file`` of the arguments.

    rcl reports a missing or malformed params file on two lines (its own log line and
    an ``RCLError``); the check here says it in one, naming the file.

    Raises
    ------
    ConfigError
        A params file does not exist, cannot be read, is not YAML or not a mapping.
    RCLError
        From ``rclpy.init`` (any other bad ``--ros-args``).
    """
    argv = sys.argv if args is None else args
    for flag, path in zip(argv, argv[1:]):
        if flag != '--params-file':
            continue
        try:
            with open(path, encoding='utf-8') as f:
                content = yaml.safe_load(f)
        except OSError as exc:
            msg = f'params file {path!r} cannot be read: {exc.strerror or exc}'
            raise ConfigError(msg) from None
        except yaml.YAMLError as exc:
            where = getattr(exc, 'problem_mark', None)
            line = f' (line {where.line + 1})' if where is not None else ''
            msg = f'params file {path!r} is not valid YAML{line}: {getattr(exc, "problem", exc)}'
            raise ConfigError(msg) from None
        if not isinstance(content, dict):
            msg = (f'params file {path!r} must map node names to ros__parameters '
                   f'(got {type(content).__name__})')
            raise ConfigError(msg)
    keep_heap()
    rclpy.init(args=args)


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
    import gc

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
    import ctypes
    import ctypes.util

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
#: The request this process holds: ``{'fd': int, 'us': int}`` (empty when none).
_wake_request: dict[str, int] = {}


def hold_cpu_wake_latency(us: int, *, device: str | None = None) -> str:
    """Keep every CPU out of idle states that take longer than ``us`` to leave, until exit.

    A node that sleeps between analysis windows wakes up slowly when its CPU
    has gone to a deep idle state: on the development VM (haltpoll idle,
    the vCPU halts and the host has to schedule it again) one window's
    analysis took p50 14.9 / p99 81 ms after 0.5 s of idle against 7.7 /
    31 ms back to back. A PM QoS request of 0 us makes idle CPUs poll
    instead: the same analysis after idle then runs about as fast as back to
    back (p50 6-10 ms there), and the node set used 7-9 % of a core instead
    of 12-16 % in most runs.
    cyclictest holds the same request while it measures (tuned's
    latency-performance profile makes a similar one); it costs power (idle
    CPUs stay awake), not CPU time of this process.

    The request lasts while this process lives (or until
    :func:`release_cpu_wake_latency`); a second, lower request in the same
    process lowers it (on the device first opened), a higher one is ignored.

    Parameters
    ----------
    us : int
        Largest wake-up latency allowed, microseconds (>= 0).
    device : str, optional
        The PM QoS device (:data:`CPU_LATENCY_DEVICE`; tests pass a file).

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
    path = CPU_LATENCY_DEVICE if device is None else device
    if _wake_request:
        if _wake_request['us'] <= us:
            return ''
        fd = _wake_request['fd']
    else:
        try:
            fd = os.open(path, os.O_WRONLY)
        except OSError as exc:
            return f'{path}: {exc.strerror or exc}'
    try:
        os.write(fd, struct.pack('=i', us))
    except OSError as exc:
        if not _wake_request:
            os.close(fd)
        return f'{path}: {exc.strerror or exc}'
    _wake_request.update(fd=fd, us=us)
    return ''


def release_cpu_wake_latency() -> None:
    """Drop the request of :func:`hold_cpu_wake_latency` (closing the device ends it)."""
    if _wake_request:
        fd = _wake_request['fd']
        _wake_request.clear()
        os.close(fd)


def held_cpu_wake_latency() -> int | None:
    """The wake-up latency this process holds, us (None: no request)."""
    return _wake_request.get('us')


def declare_wake_latency(node: Node) -> Callable[[], str]:
    """Declare ``cpu_wake_latency_us`` on ``node`` and apply it.

    -1 (the default) leaves the machine's idle policy alone; a value >= 0 is
    held with :func:`hold_cpu_wake_latency` for the life of the process. A
    request the system refuses is logged as a warning and the node runs on
    without it.

    Returns
    -------
    callable
        Gives the text for the node's diagnostics, with what the process
        holds now (several nodes in one process share the lowest request).
    """
    us = int(declare(node, 'cpu_wake_latency_us', -1,
                     'Hold a PM QoS request (/dev/cpu_dma_latency) keeping CPUs out of idle '
                     'states slower to leave than this, us; -1 leaves the system as it is. '
                     'Lowers the latency tail after idle periods at the cost of power',
                     read_only=True, value_range=(-1, 2**31 - 1)))
    why = hold_cpu_wake_latency(us) if us >= 0 else ''
    if why:
        node.get_logger().warning(f'cpu_wake_latency_us {us} not applied: {why}')
    elif us >= 0:
        node.get_logger().info(f'holding CPU wake-up latency <= {us} us (PM QoS)')

    def status() -> str:
        held = held_cpu_wake_latency()
        if us < 0:
            return 'not requested' if held is None else \
                f'not requested (this process holds {held} us)'
        if why and held is None:
            return f'{us} us not applied: {why}'
        return f'{us} us held' if held == us else f'{us} us requested, {held} us held'
    return status


def startup_error_line(prog: str, exc: BaseException) -> str:
    """One line saying why ``prog`` could not start (rcl's source locations dropped)."""
    text = re.sub(r',\s*at\s+\S+:\d+', '', str(exc))
    text = ' '.join(text.split())
    return f'{prog}: {text}'


def startup_failed(prog: str, exc: BaseException) -> int:
    """Print :func:`startup_error_line` on stderr; return the exit code 2."""
    print(startup_error_line(prog, exc), file=sys.stderr)
    return 2


def shut_down_while_running(exc: BaseException) -> bool:
    """True for an rcl error raised because the context was shut down (SIGTERM, SIGINT).

    A callback already running when the signal handler shuts the context down fails
    with ``RCLError: ... context is invalid``; that is the normal end of the node.
    """
    return isinstance(exc, RCLError) and not rclpy.ok()


class InputErrors:
    """Counts malformed messages per topic and logs them throttled.

    Parameters
    ----------
    node : Node
    throttle_s : float
        Minimum time between two log lines, s.
    """

    def __init__(self, node: Node, *, throttle_s: float = 5.0) -> None:
        self._node = node
        self._throttle_s = throttle_s
        self.counts: dict[str, int] = {}
        self.last: str = ''

    @property
    def total(self) -> int:
        """All malformed messages seen."""
        return sum(self.counts.values())

    def report(self, topic: str, error: BaseException) -> None:
        """Count and log (throttled) one bad message on ``topic``."""
        self.counts[topic] = self.counts.get(topic, 0) + 1
        self.last = f'{topic}: {error}'
        self._node.get_logger().warning(
            f'dropped malformed message ({self.counts[topic]} on {topic} so far): {error}',
            throttle_duration_sec=self._throttle_s)

    def values(self) -> dict[str, Any]:
        """Key/values for a diagnostic status."""
        out: dict[str, Any] = {'malformed_messages': self.total}
        out.update({f'malformed {t}': n for t, n in self.counts.items()})
        if self.last:
            out['last_error'] = self.last
        return out


def spin_node(prog: str, factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Run one node until SIGINT/SIGTERM: the body of every single-node ``main``.

    The Jazzy form of ros2/demos: init (:func:`ros_init`, which checks the
    params files first), ``rclpy.spin(node)``, ``except (KeyboardInterrupt,
    ExternalShutdownException): pass``, finally ``destroy_node`` and
    ``rclpy.try_shutdown()``. A bad argument, parameter or params file while
    starting is one line on stderr and exit status 2; an RCLError raised
    because the context shut down under a timer (SIGTERM) is the normal end.
    """
    from rclpy.executors import ExternalShutdownException

    try:
        ros_init(args)
    except STARTUP_ERRORS as exc:
        return startup_failed(prog, exc)
    node = None
    try:
        node = factory()
        freeze_startup_objects()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except STARTUP_ERRORS as exc:
        if node is None:
            return startup_failed(prog, exc)
        if not shut_down_while_running(exc):
            raise
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def guarded(node: Node, errors: InputErrors, topic: str,
            fn: Callable[[Any], None]) -> Callable[[Any], None]:
    """Wrap a subscription callback: bad input is counted, never raised into the executor."""
    def callback(msg: Any) -> None:
        try:
            fn(msg)
        except ValueError as exc:  # InputError, ConfigError and the core's ValueErrors
            errors.report(topic, exc)
        except Exception as exc:  # noqa: BLE001 - a node must survive any bad message
            if shut_down_while_running(exc):
                return  # publishing the result raced the shutdown: not the message's fault
            errors.report(topic, exc)
            node.get_logger().error(f'unexpected {type(exc).__name__} on {topic}: {exc}',
                                    throttle_duration_sec=5.0)
    return callback
