"""The wire format of the topics, pure (no rclpy): names, labels, arrays, JSON payloads.

Decoding reads any object with the ROS attribute names (an rclpy message, a
message decoded by ``rosbags`` from a bag), so the bag tools use it without
rclpy; :mod:`bearing_monitor.msgs` builds the rclpy messages from the
encodings made here. docs/CONTRACTS.md section 3 is the contract.
"""
