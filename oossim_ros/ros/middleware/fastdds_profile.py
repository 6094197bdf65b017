"""The package's Fast DDS profile (``fastdds_profile.xml``: 50 ms writer heartbeat).

Works around: a reliable writer re-sends a sample a reader missed only after its next
heartbeat, 3 s by Fast DDS's default; ``wait_for_all_acked`` at exit waited for it too
(ros2/rmw_fastrtps#844). Fast DDS reads the profile when the first participant is created.
Delete when: the Fast DDS in use sends a heartbeat from ``wait_for_all_acked``
(eProsima/Fast-DDS#6098, backport to 2.14.x; 2.14.5 is used here) and a CPU-starved
recorder still gets the bag's last steps without the profile.
"""

from __future__ import annotations

import os
from pathlib import Path

FASTDDS_PROFILE = Path(__file__).parent / 'fastdds_profile.xml'
PROFILE_VARIABLES = ('FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def use_fastdds_profile() -> None:
    """Point Fast DDS at the package's profile unless the user named one."""
    if not any(os.environ.get(v) for v in PROFILE_VARIABLES):
        os.environ[PROFILE_VARIABLES[0]] = str(FASTDDS_PROFILE)
