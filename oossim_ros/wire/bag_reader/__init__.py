"""The reader of the project's rosbag2 MCAP bags (``bag_writer`` writes them), for the
analysis and the tools: ``read_bag(path)`` gives every topic as numpy arrays.

Modules, from the file to the API (as ``rosbags`` splits storage, serde and reader):
``records`` (the MCAP record walk), ``chunks`` (decompression, worker threads, batches),
``columns`` (one topic's arrays while reading), ``fixed_layout`` (message records to
columns: the numpy fast path), ``decode`` (the pass over one file), ``bag_data`` (BagData,
read_bag).  No ROS imports (``mcap_ros2`` only for :meth:`BagData.messages`).
"""

from oossim_ros.wire.bag_reader.bag_data import BagData, read_bag
from oossim_ros.wire.bag_reader.fixed_layout import FIXED_LAYOUT
from oossim_ros.wire.bag_reader.records import BagError

__all__ = ['BagData', 'BagError', 'FIXED_LAYOUT', 'read_bag']
