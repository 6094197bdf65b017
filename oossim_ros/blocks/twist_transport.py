"""Rigid-body twist transport between two points of the mock-up. Pure.

A twist [v_A; ω] (world axes) of point A gives the twist of point B on the same body:
v_B = v_A + ω × (B − A), ω unchanged.
"""


def shift_twist(twist, offset_world) -> list[float]:
    """Twist of the point ``A + offset_world`` from the twist of A (floats)."""
    v0, v1, v2, w0, w1, w2 = (float(x) for x in twist)
    r0, r1, r2 = (float(x) for x in offset_world)
    return [v0 + (w1 * r2 - w2 * r1), v1 + (w2 * r0 - w0 * r2), v2 + (w0 * r1 - w1 * r0),
            w0, w1, w2]


def com_to_sensor(twist_com, com_offset_world) -> list[float]:
    """COM twist -> twist of the sensor origin S (COM = S + r, r in world axes)."""
    r0, r1, r2 = (float(x) for x in com_offset_world)
    return shift_twist(twist_com, (-r0, -r1, -r2))


def sensor_to_com(twist_sensor, com_offset_world) -> list[float]:
    """Twist of S -> COM twist (COM = S + r, r in world axes)."""
    return shift_twist(twist_sensor, com_offset_world)
