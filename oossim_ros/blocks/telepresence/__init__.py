"""Telepresence: an operator at a haptic device drives the slave's tool over a delayed,
lossy bilateral channel with TDPA at both ends. Pure blocks (no ROS), one concept each."""
