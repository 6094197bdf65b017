"""Thin rclpy nodes: parameters, topics and timing wired to the pure modules."""
