"""bearing_monitor: rolling-bearing condition monitoring for ROS 2 Jazzy."""

__version__ = '0.1.0'
