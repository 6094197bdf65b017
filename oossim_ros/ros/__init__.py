"""Thin rclpy nodes: parameters, topics and timing wired to the pure modules."""

from oossim_ros.ros.middleware import venv_libs

venv_libs.ensure()      # before rclpy loads any type support (middleware/venv_libs.py)
