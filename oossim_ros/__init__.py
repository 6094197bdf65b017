"""oossim_ros: a ROS 2 node graph simulating the DLR OOS-SIM on-orbit-servicing facility."""

__version__ = '0.1.0'
