"""Run the same scenarios on both ArmPlant back-ends (MuJoCo, Pinocchio) and compare.

    python -m oossim_ros.tools.compare_backends [--period 0.001] [--substeps 2]

Scenarios (seed 002's method: same scenario, same controller, same machine):
  free     : a smooth (minimum-jerk) 1.1 s move of S by (0.2, 0, 0.1) m and
             (0, 0.1, 0.2) rad (peak acceleration ≈ 1 m/s²), then 0.4 s hold; a push
             on the COM during 0.4–0.7 s (the FT compensation must give it back);
  contact  : approach the wall at 0.05 m/s for 0.8 s (gap 15 mm), hold 0.4 s;
  vibration: joint A3 (elbow) commanded q0 ± 50° on alternate control steps with the
             seed's PD gains P = 200, D = 2 applied to the *armature voltage*
             (V/rad, V·s/rad at the joint; gravity and friction feed-forward stay on),
             the joint target going straight to the servo (no IK). A real drive cannot follow: the
             joint speed is bounded by what the motor delivers, the no-load speed
             V_max/(Ke·N) (exceeded only by an overhauling load, at most up to
             (V_max + R·I_max)/(Ke·N) where the braking current hits its limit). Also
             run: P = 2·10⁴ (voltage saturated every step) and a single 50° slew with
             P = 2·10⁴ (the speed climbs to the no-load speed).
Printed: RMSE between the back-ends of the TCP position (mm), attitude (mrad), joint
angles (mrad) and contact force (N); per back-end the step rate, the FT compensation
residual, the twist delay/bandwidth, and the vibration figures.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.plant import ArmPlant
from oossim_ros.blocks.ft_sensor.compensation import FtCompensation

BACKENDS = ('mujoco', 'pinocchio')
VIB_JOINT = 2                     # A3, the elbow
VIB_AMPLITUDE = math.radians(50.0)


def min_jerk_speed(t: float, duration: float) -> float:
    """Speed factor of a unit minimum-jerk move (integral 1 over ``duration``)."""
    s = min(max(t / duration, 0.0), 1.0)
    return 30.0 * s * s * (1.0 - s) ** 2 / duration


FREE_MOVE = np.array([0.2, 0.0, 0.1, 0.0, 0.1, 0.2])     # m, rad
FREE_DURATION = 1.1


def free_profile(t: float) -> np.ndarray:
    return FREE_MOVE * min_jerk_speed(t, FREE_DURATION)


def record(plant: ArmPlant, command: Callable[[int], np.ndarray], steps: int,
           comp: FtCompensation | None = None,
           push: Callable[[int], np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """Step ``plant`` with command(k) (and the external wrench push(k) on the COM) and
    record its outputs after every step; ``residual`` = compensated FT wrench − contact
    wrench − push."""
    out: dict[str, list] = {k: [] for k in ('pos', 'rot', 'twist', 'acc', 'q', 'qd',
                                            'contact', 'wrench', 'residual', 'pen')}
    t0 = time.process_time()          # this process's CPU time: the machine may be shared
    ext = np.zeros(6)
    for k in range(steps):
        if push is not None:
            ext = np.asarray(push(k), float)
            plant.set_external_wrench(ext)
        plant.step(command(k))
        pos, quat = plant.tcp_pose()
        r = rotation.to_matrix(quat)
        out['pos'].append(pos)
        out['rot'].append(r)
        out['twist'].append(plant.tcp_twist())
        out['acc'].append(plant.tcp_acceleration())
        out['q'].append(plant.joint_positions())
        out['qd'].append(plant.joint_velocities())
        out['contact'].append(plant.contact_wrench_world())
        out['wrench'].append(plant.flange_wrench())
        out['pen'].append(plant.contact_penetration()[0])
        if comp is not None:
            out['residual'].append(comp.contact_wrench(out['wrench'][-1], r, out['twist'][-1],
                                                       out['acc'][-1]) - out['contact'][-1]
                                   - ext)
    cpu = time.process_time() - t0
    res = {k: np.array(v) for k, v in out.items()}
    res['rate'] = np.array(steps / cpu)    # incl. the recording and the FT compensation
    res['events'] = dict(plant.limit_events)
    return res


def compensator(plant: ArmPlant) -> FtCompensation:
    pay = plant.payload
    return FtCompensation.from_params(payload_mass=pay.mass, payload_com=pay.com,
                                      payload_inertia=pay.inertia.ravel(),
                                      gravity=[0.0, 0.0, -9.81], noise_force_std=0.0,
                                      noise_torque_std=0.0)


FREE_PUSH = np.array([0.0, 20.0, -10.0, 2.0, 0.0, -1.0])   # N, N·m on the COM, 0.4–0.7 s


def free_motion(backend: str, duration: float = 1.5, push: bool = True, **kw
                ) -> dict[str, np.ndarray]:
    """The free-motion scenario; with ``push`` a 20 N/10 N push (and 2 N·m/1 N·m) on the
    COM during 0.4–0.7 s, i.e. while the mock-up accelerates."""
    p = ArmPlant.from_params(backend=backend, contact_enabled=False, **kw)
    T = p.control_period
    pushes = (lambda k: FREE_PUSH if 0.4 <= k * T < 0.7 else np.zeros(6)) if push else None
    return record(p, lambda k: free_profile(k * T), int(round(duration / T)), compensator(p),
                  pushes)


def contact(backend: str, speed: float = 0.05, approach: float = 0.8, hold: float = 0.4,
            **kw) -> dict[str, np.ndarray]:
    p = ArmPlant.from_params(backend=backend, **kw)
    T = p.control_period
    n_in = int(round(approach / T))
    cmd = np.array([speed, 0, 0, 0, 0, 0])
    return record(p, lambda k: cmd if k < n_in else np.zeros(6),
                  n_in + int(round(hold / T)), compensator(p))


def vibration(backend: str, kp: float = 200.0, kd: float = 2.0, mode: str = 'alternate',
              duration: float = 1.0, joint: int = VIB_JOINT, **kw) -> dict[str, float]:
    """Joint ``joint`` commanded q0 ± 50° every step ('alternate') or q0 + 50° ('slew'),
    PD on the armature voltage with (kp, kd)."""
    p = ArmPlant.from_params(backend=backend, contact_enabled=False, **kw)
    p.motors.kp[joint], p.motors.kd[joint] = kp, kd
    q0 = p.joint_positions()
    qd, volt, cur = [], [], []
    for k in range(int(round(duration / p.control_period))):
        qt = q0.copy()
        sign = 1.0 if (mode == 'slew' or k % 2 == 0) else -1.0
        qt[joint] += sign * VIB_AMPLITUDE
        p.step_joints(qt)
        qd.append(p.joint_velocities()[joint])
        volt.append(p.motor_voltages()[joint])
        cur.append(p.motor_currents()[joint])
    mp = p.motor_params
    q_end = p.joint_positions()[joint] - q0[joint]
    return dict(max_speed=float(np.max(np.abs(qd))), no_load=float(mp.no_load_speed[joint]),
                brake_bound=float((mp.voltage_max[joint] + mp.resistance[joint] *
                                   mp.current_max[joint]) /
                                  (mp.emf_constant[joint] * mp.gear_ratio[joint])),
                max_voltage=float(np.max(np.abs(volt))), v_max=float(mp.voltage_max[joint]),
                max_current=float(np.max(np.abs(cur))), i_max=float(mp.current_max[joint]),
                excursion=float(q_end))


def twist_response(backend: str, axis: int = 0, amplitude: float = 0.01, **kw
                   ) -> dict[str, float | np.ndarray]:
    """Commanded vs achieved twist of S along ``axis``: step delay (50 % of a velocity
    step, ms), overshoot, and a multisine frequency response (1–60 Hz, 1 s period after a
    0.5 s run-in): gain, phase delay, −3 dB bandwidth (Hz)."""
    p = ArmPlant.from_params(backend=backend, contact_enabled=False, **kw)
    T = p.control_period
    n = int(round(0.2 / T))
    cmd = np.zeros(6)
    cmd[axis] = 2 * amplitude
    y = np.array([(p.step(cmd), p.tcp_twist()[axis])[1] for _ in range(n)]) / cmd[axis]
    t = (np.arange(n) + 1) * T
    i = int(np.argmax(y >= 0.5))
    t50 = t[i - 1] + (0.5 - y[i - 1]) / (y[i] - y[i - 1]) * T
    p = ArmPlant.from_params(backend=backend, contact_enabled=False, **kw)
    freqs = np.array([1, 2, 3, 5, 8, 12, 16, 20, 25, 30, 40, 50, 60])
    phase0 = np.pi * np.arange(freqs.size) ** 2 / freqs.size      # Schroeder phases
    m, run_in = int(round(1.0 / T)), int(round(0.5 / T))
    u, yy = np.empty(m + run_in), np.empty(m + run_in)
    for k in range(m + run_in):
        c = np.zeros(6)
        c[axis] = amplitude * np.sum(np.sin(2 * np.pi * freqs * k * T + phase0))
        p.step(c)
        u[k], yy[k] = c[axis], p.tcp_twist()[axis]
    h = np.fft.rfft(yy[run_in:])[freqs] / np.fft.rfft(u[run_in:])[freqs]
    gain = np.abs(h)
    delay = -np.unwrap(np.angle(h)) / (2 * np.pi * freqs)
    below = np.nonzero(gain < 1 / math.sqrt(2))[0]
    bw = math.nan
    if below.size and below[0] > 0:
        j = below[0]
        bw = float(freqs[j - 1] + (1 / math.sqrt(2) - gain[j - 1]) / (gain[j] - gain[j - 1]) *
                   (freqs[j] - freqs[j - 1]))
    return dict(step_delay_ms=float(t50 * 1e3), overshoot=float(y.max() - 1.0),
                bandwidth_hz=bw, freqs=freqs, gain=gain, phase_delay_ms=delay * 1e3)


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=-1))))


def attitude_rmse(ra: np.ndarray, rb: np.ndarray) -> float:
    ang = [math.acos(max(-1.0, min(1.0, (np.trace(x.T @ y) - 1) / 2))) for x, y in zip(ra, rb)]
    return float(np.sqrt(np.mean(np.square(ang))))


def compare(runs: dict[str, dict[str, np.ndarray]]) -> dict[str, float]:
    a, b = (runs[k] for k in BACKENDS)
    return dict(pos_mm=rmse(a['pos'], b['pos']) * 1e3,
                att_mrad=attitude_rmse(a['rot'], b['rot']) * 1e3,
                joints_mrad=rmse(a['q'], b['q']) * 1e3,
                force_n=rmse(a['contact'][:, :3], b['contact'][:, :3]))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    ap.add_argument('--period', type=float, default=0.001, help='control period T, s')
    ap.add_argument('--substeps', type=int, default=2)
    args = ap.parse_args(argv)
    kw = dict(control_period=args.period, substeps=args.substeps)
    print(f'ArmPlant back-ends at T = {args.period * 1e3:g} ms, {args.substeps} substeps')
    for name, fn in (('free motion', free_motion), ('wall contact', contact)):
        runs = {b: fn(b, **kw) for b in BACKENDS}
        c = compare(runs)
        print(f'\n[{name}] RMSE mujoco vs pinocchio: TCP {c["pos_mm"]:.3g} mm, '
              f'{c["att_mrad"]:.3g} mrad; joints {c["joints_mrad"]:.3g} mrad; '
              f'contact force {c["force_n"]:.3g} N')
        for b, r in runs.items():
            res = np.abs(r['residual'])
            extra = ''
            if name == 'wall contact':
                extra = (f', final |F| {np.linalg.norm(r["contact"][-1, :3]):.1f} N at '
                         f'{r["pen"][-1] * 1e3:.2f} mm')
            print(f'  {b:9s}: {float(r["rate"]):6.0f} steps/s (CPU, with recording), peak |a| '
                  f'{np.abs(r["acc"][:, :3]).max():.2f} m/s², FT compensation residual '
                  f'{res[:, :3].max():.2e} N / {res[:, 3:].max():.2e} N·m{extra}, '
                  f'limit events {sum(r["events"].values())}')
    print('\n[twist response] commanded vs achieved, x translation (0.01 m/s multisine)')
    for b in BACKENDS:
        r = twist_response(b, **kw)
        print(f'  {b:9s}: step delay (50 %) {r["step_delay_ms"]:.2f} ms, overshoot '
              f'{r["overshoot"] * 100:.1f} %, -3 dB bandwidth {r["bandwidth_hz"]:.1f} Hz, '
              f'phase delay at 1 Hz {r["phase_delay_ms"][0]:.2f} ms')
    print('\n[vibration] A3 commanded q0 ± 50° every step; PD on the armature voltage')
    for label, kp, kd, mode in (('P=200 V/rad, D=2 V·s/rad', 200.0, 2.0, 'alternate'),
                                ('P=2e4 (saturating)', 2e4, 2.0, 'alternate'),
                                ('P=2e4, single 50° slew', 2e4, 2.0, 'slew')):
        for b in BACKENDS:
            v = vibration(b, kp, kd, mode, **kw)
            print(f'  {label:26s} {b:9s}: max |q̇| {v["max_speed"]:.3f} rad/s (no-load '
                  f'{v["no_load"]:.3f}, braking bound {v["brake_bound"]:.3f}), max |V| '
                  f'{v["max_voltage"]:.0f}/{v["v_max"]:.0f} V, max |i| '
                  f'{v["max_current"]:.1f}/{v["i_max"]:.0f} A, joint moved '
                  f'{math.degrees(v["excursion"]):.2f}°')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
