"""Several rigs' node sets in one process, on one single-threaded executor.

``python -m bearing_monitor.nodes.fleet /rig1 /rig2 --ros-args --params-file
config/simulator.yaml ...`` builds a simulator, an envelope and a diagnosis
node in each namespace given (``Node(..., namespace=...)``, as ``monitor``
builds one set in the namespace of ``__ns``) and spins all of them on one
executor. Each rig's topics are its own (``/rig1/bearing/accel``, ...);
``/diagnostics`` is shared and tells the rigs apart by node name. Params
files apply as for separate processes: ``/**/simulator_node:`` keys to every
rig, ``/rig2/simulator_node:`` keys to one.

Do not add ``-r __ns:=...``: a namespace remap applies to every node of the
process and would put all rigs in one namespace.

benchmarks/fleet.py measures this deployment against one ``monitor``
process per rig.
"""

from __future__ import annotations

import functools
import sys
from collections.abc import Callable

from rclpy.node import Node
from rclpy.utilities import remove_ros_args

from bearing_monitor.errors import InputError
from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
from bearing_monitor.nodes.envelope_node import EnvelopeNode
from bearing_monitor.nodes.process import spin_nodes
from bearing_monitor.nodes.simulator_node import SimulatorNode
from bearing_monitor.wire.topics import check_namespace

__all__ = ['main', 'rig_factories']

_USAGE = 'usage: fleet NAMESPACE [NAMESPACE ...] [--ros-args ...]'


def rig_factories(namespaces: list[str]) -> list[Callable[[], Node]]:
    """Node factories of one node set per namespace (simulator, envelope, diagnosis).

    Raises
    ------
    InputError
        A namespace that is not a ROS namespace, the root namespace, or one
        given twice (two rigs would share their topics).
    """
    checked = [check_namespace(ns) for ns in namespaces]
    if not checked:
        msg = 'no namespace given: one per rig, e.g. /rig1 /rig2'
        raise InputError(msg)
    repeated = sorted({ns for ns in checked if checked.count(ns) > 1 or ns == '/'})
    if repeated:
        msg = (f'namespaces must be distinct and not the root namespace (got {repeated[0]!r}): '
               'two rigs in one namespace read each other\'s blocks')
        raise InputError(msg)
    return [functools.partial(cls, namespace=ns) for ns in checked
            for cls in (SimulatorNode, EnvelopeNode, DiagnosisNode)]


def main(args: list[str] | None = None) -> int:
    """Run one node set per namespace named on the command line, in this process."""
    argv = sys.argv if args is None else args
    words = remove_ros_args(args=argv)[1:]
    if not words or any(w.startswith('-') for w in words):
        print(_USAGE, file=sys.stderr)
        return 2
    try:
        factories = rig_factories(words)
    except InputError as exc:
        print(f'fleet: {exc}', file=sys.stderr)
        return 2
    return spin_nodes('fleet', factories, args)


if __name__ == '__main__':
    sys.exit(main())
