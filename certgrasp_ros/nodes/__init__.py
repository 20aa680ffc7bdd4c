"""Thin rclpy nodes over the plain-Python core (`ros2 run certgrasp_ros <name>`)."""
