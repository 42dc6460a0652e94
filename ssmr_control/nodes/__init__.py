"""ROS 2 nodes (rclpy). Thin: parameters -> frozen dataclass -> core -> messages."""
