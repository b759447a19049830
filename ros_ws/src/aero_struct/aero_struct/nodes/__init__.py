"""ROS 2 adapters of aero_struct (the only part of the package that imports rclpy)."""
