"""The bag tools' type hashes against what rclpy itself reports on the graph."""

from __future__ import annotations

import pytest

from bearing_monitor.bag.typestore import type_definition

#: std_msgs/msg/String hash as listed by rosbag2 in its reference metadata.yaml
STRING_RIHS01 = 'RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18'

pytestmark = pytest.mark.timeout(60)


def test_type_hashes_equal_what_rclpy_reports(ros_domain: int) -> None:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from std_msgs.msg import Float32MultiArray, String

    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node('hash_probe', context=ctx)
        types = {'/a': Float32MultiArray, '/b': String, '/c': DiagnosticArray}
        for topic, cls in types.items():
            node.create_publisher(cls, topic, 10)
        reported = {t: str(node.get_publishers_info_by_topic(t)[0].topic_type_hash)
                    for t in types}
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    assert reported['/a'] == type_definition('std_msgs/msg/Float32MultiArray')[1]
    assert reported['/b'] == type_definition('std_msgs/msg/String')[1] == STRING_RIHS01
    assert reported['/c'] == type_definition('diagnostic_msgs/msg/DiagnosticArray')[1]
