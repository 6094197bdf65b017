"""The telepresence haptic device and the slave's tool point (blocks.telepresence, pure)."""

import math

import pytest

from oossim_ros.blocks.telepresence.haptic_device import HapticDevice, saturate
from oossim_ros.blocks.telepresence.slave_tool import ToolPoint
from oossim_ros.config.blocks import HapticDeviceConfig, ToolConfig
from oossim_ros.config.schema import ParameterError

T = 0.001


def test_force_limit_scales_the_command():
    dev = HapticDevice(HapticDeviceConfig())
    dev.step((0.0, 0.0, 0.0), (30.0, 30.0, 0.0))
    fx, fy, fz = dev.applied
    assert math.hypot(fx, fy) == pytest.approx(12.0) and fx == pytest.approx(fy) and fz == 0.0
    assert saturate((3.0, 4.0, 0.0), 10.0) == (3.0, 4.0, 0.0)


def test_free_handle_under_a_constant_force():
    """M·v̇ + B·v = F: v(t) = F/B·(1 − e^(−Bt/M)) (semi-implicit Euler, 0.5 %)."""
    c = HapticDeviceConfig()
    dev = HapticDevice(c)
    for _ in range(300):
        dev.step((0.0, 0.0, 0.0), (0.05, 0.0, 0.0))
    expect = 0.05 / c.device_damping * (1 - math.exp(-c.device_damping * 0.3 / c.device_mass))
    assert dev.velocity[0] == pytest.approx(expect, rel=5e-3)
    assert dev.velocity[1] == dev.velocity[2] == 0.0


def test_free_velocity_and_compliance_predict_the_step():
    """What the master's exact observer relies on: v(k+1) = v_f + (T/M)·F_cmd."""
    dev = HapticDevice(HapticDeviceConfig())
    reach = 0.0
    for k in range(600):
        hand = (3 * math.sin(0.01 * k), -2.0, 1.5 * math.cos(0.03 * k))
        cmd = (-2.0 * math.cos(0.07 * k), 1.0, 0.5)
        predicted = tuple(vf + dev.compliance * f
                          for vf, f in zip(dev.free_velocity(hand), cmd))
        dev.step(hand, cmd)
        assert dev.velocity == pytest.approx(predicted, abs=1e-15)
        reach = max(reach, math.hypot(dev.position[0], dev.position[1]))
    assert reach > HapticDeviceConfig().workspace_radius     # through the walls too


def test_workspace_walls_are_passive():
    """A free handle thrown radially at the wall comes back slower, never faster, and is
    kept in: the sampled wall (B_w ≥ K_w·T/2) does not create energy."""
    c = HapticDeviceConfig(device_damping=0.0, initial_position=(0.079, 0.0, 0.0))
    for speed in (0.05, 0.3, 1.0):
        dev = HapticDevice(c)
        dev.velocity = (speed, 0.0, 0.0)
        deepest = 0.0
        while dev.position[0] >= 0.079:
            dev.step((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            deepest = max(deepest, dev.position[0] - c.workspace_radius)
        assert -speed < dev.velocity[0] < -0.3 * speed
        assert deepest < speed * math.sqrt(c.device_mass / c.wall_stiffness)
    with pytest.raises(ParameterError, match='wall_damping'):
        HapticDeviceConfig(wall_stiffness=1e5, wall_damping=10.0)


def test_tool_follows_the_command_through_its_lag():
    c = ToolConfig(environment='free')
    tool = ToolPoint(c)
    for _ in range(int(c.lag / T)):
        tool.step(tool.filter((0.1, 0.0, 0.0)))
    assert tool.velocity[0] == pytest.approx(0.1 * (1 - math.exp(-1)), rel=1e-9)


def test_wall_pushes_back_and_never_pulls():
    c = ToolConfig(wall_position=0.0)
    tool = ToolPoint(c)
    tool.step((0.001 / T, 0.0, 0.0))                 # 1 mm in, at 1 m/s
    f = tool.force()
    assert f == pytest.approx((-(c.wall_stiffness * 1e-3 + c.wall_damping * 1.0), 0.0, 0.0))
    tool.step((-0.0005 / T, 0.0, 0.0))               # 0.5 mm out, fast: the damper would pull
    assert tool.force() == (0.0, 0.0, 0.0)
    tool.set_environment('free', 0.0, c.wall_stiffness, c.wall_damping)
    tool.step((0.0, 0.0, 0.0))
    assert tool.force() == (0.0, 0.0, 0.0)
