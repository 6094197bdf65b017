"""Running the loop's blocks: the block runner (stamp matching around a block's step
object) that the nodes, the composed process and the pure loop share, the in-process
bus, the pure loop and the plant's stepper with its clocks. Pure (no ROS)."""
