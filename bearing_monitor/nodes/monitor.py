"""All three nodes in one process, on one single-threaded executor.

``monitor --ros-args --params-file config/simulator.yaml --params-file
config/envelope.yaml --params-file config/diagnosis.yaml`` (each file's
top-level key names the node it configures). Messages between the nodes still
go through the middleware, so the topics can be watched and recorded as when
the nodes run apart.
"""

from __future__ import annotations

import sys

from bearing_monitor.nodes.diagnosis_node import DiagnosisNode
from bearing_monitor.nodes.envelope_node import EnvelopeNode
from bearing_monitor.nodes.process import spin_nodes
from bearing_monitor.nodes.simulator_node import SimulatorNode


def main(args: list[str] | None = None) -> int:
    """Run simulator, envelope and diagnosis nodes in this process."""
    return spin_nodes('monitor', [SimulatorNode, EnvelopeNode, DiagnosisNode], args)


if __name__ == '__main__':
    sys.exit(main())
