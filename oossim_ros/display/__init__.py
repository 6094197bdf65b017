"""What a viewer draws (Foxglove, RViz): the hall's shapes from the plant's MuJoCo model,
the robots' URDF with visuals, the display rate. Pure (numpy + mujoco, no ROS); the
ROS side (publishers, the recorder's tap) is ``oossim_ros.ros.display``. docs/display.md
"""


def display_every(rate_hz: float, period_s: float) -> int:
    """Steps between two display frames at ``rate_hz`` (decimated from the loop by step
    count: every ``round(1 / (rate·T))`` steps, at least 1); 0 when the rate is 0 (off)."""
    if rate_hz <= 0:
        return 0
    return max(1, int(round(1.0 / (rate_hz * period_s))))
