"""ROS 2 nodes of the analysis package (the only part of it that imports rclpy)."""
