"""All three nodes in one process, on one single-threaded executor.

``monitor --ros-args --params-file config/simulator.yaml --params-file
config/envelope.yaml --params-file config/diagnosis.yaml`` (each file's
top-level key names the node it configures). Messages between the nodes still
go through the middleware, so the topics can be watched and recorded as when
the nodes run apart.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from bearing_monitor.nodes.common import (STARTUP_ERRORS, freeze_startup_objects, ros_init,
                                          shut_down_while_running, startup_failed)
from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
from bearing_monitor.nodes.envelope_node import EnvelopeNode
from bearing_monitor.nodes.simulator_node import SimulatorNode


def main(args: list[str] | None = None) -> int:
    """Run simulator, envelope and diagnosis nodes in this process."""
    try:
        ros_init(args)
    except STARTUP_ERRORS as exc:
        return startup_failed('monitor', exc)
    nodes = []
    started = False
    executor = SingleThreadedExecutor()
    try:
        for cls in (SimulatorNode, EnvelopeNode, DiagnosisNode):
            nodes.append(cls())
            executor.add_node(nodes[-1])
        started = True
        freeze_startup_objects()
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except STARTUP_ERRORS as exc:
        if not started:
            return startup_failed('monitor', exc)
        if not shut_down_while_running(exc):
            raise
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
