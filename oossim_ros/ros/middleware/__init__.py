"""Workarounds for rclpy / rmw_fastrtps / Fast DDS behaviour, one module each; the table
(workaround, upstream issue, where used, delete when) is README.md beside this file."""
