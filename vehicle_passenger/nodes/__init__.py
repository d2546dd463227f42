"""Thin rclpy nodes: declare parameters, convert messages, call the model or the recorder."""
