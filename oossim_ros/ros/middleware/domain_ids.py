"""ROS_DOMAIN_IDs for the tests' graphs.

Works around: Fast DDS derives its UDP ports from the domain ID (7400 + 250·d + …); for
domains 102-214 they fall in Linux's ephemeral range 32768-60999, where any socket may
already hold them (documented: docs.ros.org, Jazzy, "About Domain ID"). run_sim.sh picks
1-99 by default; the tests take 215-232, above that range and apart from a user's runs.
Delete when: the tests' graphs use no domain-derived ports (a platform limit, not a bug).
"""

from __future__ import annotations

TEST_DOMAINS = range(215, 233)


def domain_for_test(key: int) -> int:
    """A domain in ``TEST_DOMAINS`` for ``key`` (callers vary it per run and process)."""
    return TEST_DOMAINS.start + key % len(TEST_DOMAINS)
