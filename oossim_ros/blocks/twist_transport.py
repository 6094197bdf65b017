"""Rigid-body twist transport between two points of the mock-up. Pure.

A twist [v_A; ω] (world axes) of point A gives the twist of point B on the same body:
v_B = v_A + ω × (B − A), ω unchanged.
"""

import numpy as np

from oossim_ros.blocks import rotation


def shift_twist(twist: np.ndarray, offset_world: np.ndarray) -> np.ndarray:
    """Twist of the point ``A + offset_world`` from the twist of A."""
    v, w = twist[:3], twist[3:]
    return np.concatenate((v + rotation.cross(w, offset_world), w))


def com_to_sensor(twist_com: np.ndarray, com_offset_world: np.ndarray) -> np.ndarray:
    """COM twist -> twist of the sensor origin S (COM = S + r, r in world axes)."""
    return shift_twist(twist_com, -np.asarray(com_offset_world, float))


def sensor_to_com(twist_sensor: np.ndarray, com_offset_world: np.ndarray) -> np.ndarray:
    """Twist of S -> COM twist (COM = S + r, r in world axes)."""
    return shift_twist(twist_sensor, np.asarray(com_offset_world, float))
