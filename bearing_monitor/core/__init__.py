"""Pure physics and signal-processing core (numpy/scipy/numba; never rclpy)."""
