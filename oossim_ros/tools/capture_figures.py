"""The capture's figures (docs/servicer.md, scenario capture): the graph's computation (``runner.pure_loop.run_pure``,
bit for bit the graph's bags) of ``config/capture.yaml`` at several delays, with TDPA on and
off, the euler integrator and a noise-free sensor, each against its orbit reference.

    .venv/bin/python -m oossim_ros.tools.capture_figures [--after 10] [--jobs 2] [--only NAME]

Prints one row per case: capture time (orbit's), relative rate 5 s after the capture,
momentum drift of bus + arm + client over the run (N·s, N·m·s; relative to ‖p₀‖, ‖L₀‖),
the bases' pose error against the orbit run up to ``--after`` s after the capture, the
kinetic energy of the pair at the capture and at the end, and the TDPA's observed energy
and dissipation (client chain / servicer chain).
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from oossim_ros.runner.pure_loop import run_pure

CASES = {
    '0 ms': [],
    '20 ms': [('delay_channel', 'delay_ms', 20.0)],
    '20 ms, TDPA off': [('delay_channel', 'delay_ms', 20.0), ('tdpa', 'pc_mode', 'off')],
    '100 ms': [('delay_channel', 'delay_ms', 100.0)],
    '100 ms, TDPA off': [('delay_channel', 'delay_ms', 100.0), ('tdpa', 'pc_mode', 'off')],
    '0 ms, euler': [('satellite_dynamics', 'integrator', 'euler')],
    '0 ms, no FT noise': [('ft_sensor', 'noise_force_std', 0.0),
                          ('ft_sensor', 'noise_torque_std', 0.0)],
}
ORBIT_CAPTURE = 10.92        # s, the orbit reference's (sizes the runs; each is printed)


def case(name: str, after: float) -> dict:
    from oossim_ros import loop
    from oossim_ros.analysis import capture as cap
    from oossim_ros.analysis import capture_run
    from oossim_ros.tools.loop_ceiling import scenario_parameters
    from oossim_ros.wire import topics as t

    params = scenario_parameters('capture', CASES[name])
    steps = int(round((ORBIT_CAPTURE + 1.0 + after) / params['robot_plant']['control_period']))
    t0 = time.perf_counter()
    pure = run_pure(params, steps)
    wall = time.perf_counter() - t0
    data = capture_run.from_pure(pure, params['robot_plant']['control_period'])
    fig = capture_run.analyze(params, data)
    orbit = capture_run.orbit_of(params)
    series = capture_run.facility_series(data)
    od = orbit.model.createData()
    ev = fig['capture']
    out = {'name': name, 'wall_s': wall, 'steps': steps, 'captured': ev['captured'],
           'capture_s': ev['time'], 'orbit_capture_s': fig['reference_capture']['time'],
           'mujoco_check': fig['mujoco_check']}
    post = fig.get('post_capture') or {}
    out['rate_5s_deg_s'] = math.degrees(post.get('at_end', math.nan))
    d = fig['momentum_drift']
    out.update(dp=d['linear'], dL=d['angular'], dp_rel=d['linear_relative'],
               dL_rel=d['angular_relative'])
    err = fig['pose_error']
    sel = err['t'] <= (ev['time'] if ev['captured'] else math.inf) + after + 1e-9
    for body in ('bus', 'client'):
        out[f'{body}_mm'] = float(np.max(err[body]['position_mm'][sel]))
        out[f'{body}_deg'] = float(np.max(err[body]['attitude_deg'][sel]))
    if ev['captured']:
        k = ev['index']
        out['ke_capture_J'] = orbit.kinetic_energy(od, *cap.pinocchio_state(orbit, series, k))
    out['ke_end_J'] = orbit.kinetic_energy(od, *cap.pinocchio_state(orbit, series, -1))
    for chain, topic in (('client', t.TDPA_RECORD), ('servicer', t.within('servicer', t.TDPA_RECORD))):
        rec = pure[topic]
        out[f'W_{chain}_J'], out[f'Ed_{chain}_J'] = float(rec[-1, 0]), float(rec[-1, 1])
    return out


def row(r: dict) -> str:
    return (f"| {r['name']} | {r['capture_s']:.2f} ({r['orbit_capture_s']:.2f}) | "
            f"{r['rate_5s_deg_s']:.2g} | {r['dp']:.3f} / {r['dL']:.3f} "
            f"({100 * r['dp_rel']:.0f} % / {100 * r['dL_rel']:.0f} %) | "
            f"{r['bus_mm']:.2f} mm, {r['bus_deg']:.2f}° | {r['client_mm']:.2f} mm, "
            f"{r['client_deg']:.2f}° | {r.get('ke_capture_J', math.nan):.2g} → "
            f"{r['ke_end_J']:.2g} | {r['W_client_J']:.2g} / {r['W_servicer_J']:.2g} | "
            f"{r['Ed_client_J']:.2g} / {r['Ed_servicer_J']:.2g} |")


HEADER = ('| case | captured at, s (orbit) | relative rate +5 s, °/s | momentum drift '
          'p / L (of ‖p₀‖, ‖L₀‖) | bus pose error | client pose error | kinetic energy, J '
          '(capture → end) | TDPA W, J (client / servicer) | TDPA E_d, J |\n'
          '|---|---|---|---|---|---|---|---|---|')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='capture_figures', description=__doc__.split('\n')[0])
    ap.add_argument('--after', type=float, default=10.0, help='s simulated after the capture')
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--only', action='append', choices=list(CASES))
    a = ap.parse_args(argv)
    names = a.only or list(CASES)
    with ProcessPoolExecutor(a.jobs) as pool:
        results = list(pool.map(case, names, [a.after] * len(names)))
    print(HEADER)
    for r in results:
        print(row(r))
    print(f"(pure loop, {results[0]['steps']} steps per case, "
          f"{sum(r['wall_s'] for r in results):.0f} s wall in all; MuJoCo's momentum "
          f"against the analysis's: {max(r['mujoco_check'] for r in results):.1e} at most)")
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
