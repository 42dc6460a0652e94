"""The ROS-free controller: the mission runner, the odometry guard, the step the node calls,
and the parameter specs and frozen configurations. No rclpy.
"""
