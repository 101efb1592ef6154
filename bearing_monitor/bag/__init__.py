"""rosbag2-format MCAP bags: writing, tolerant reading, repair.

``writer`` writes Jazzy bags (metadata version 9), ``reader`` reads them back
(also damaged ones, reporting what is wrong), ``repair`` rebuilds what a
killed recorder could not finish. None of them imports rclpy.
"""
