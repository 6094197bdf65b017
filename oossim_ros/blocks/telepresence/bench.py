"""Per-step cost of each telepresence block, in µs (their step alone, in the closed loop's
order, after a warm-up). Pure."""

from __future__ import annotations

import time

from oossim_ros.blocks.telepresence.bilateral_loop import loop


def step_costs(steps: int = 4000, round_trip_ms: float = 560.0, **loop_args) -> dict[str, float]:
    """µs per step of operator (arm and msd), device, master, link (one direction), slave,
    tool, and the whole loop step, pushing into the wall with jitter and loss."""
    loop_args = {'jitter_ms': 20.0, 'loss': 0.05, 'burst': 5.0, **loop_args}
    costs = {}
    for model in ('arm', 'msd'):
        lp = loop(round_trip_ms, operator={'model': model}, **loop_args)
        lp.apply({'target': (0.05, 0.0, 0.0), 'duration': 1.0})
        for _ in range(steps // 4):
            lp.step()
        clock = time.perf_counter
        acc = dict.fromkeys(('operator', 'device', 'master', 'link', 'slave', 'tool'), 0.0)
        dev, tool, master, slave = lp.device, lp.tool, lp.master, lp.slave
        start = clock()
        for _ in range(steps):
            t0 = clock()
            x, v = dev.position, dev.velocity
            fh = lp.operator.step(x, v)
            t1 = clock()
            vf, c = dev.free_velocity(fh), dev.compliance
            t2 = clock()
            fm, tx_m = master.step(v, x, lp.received, vf, c)
            t3 = clock()
            dev.step(fh, fm)
            t4 = clock()
            rx_m = lp.forward.push(tx_m)
            t5 = clock()
            fs = tool.force()
            vs, tx_s = slave.step(fs, rx_m, tool.filter(rx_m.velocity))
            t6 = clock()
            tool.step(vs)
            t7 = clock()
            lp.received = lp.backward.push(tx_s)
            t8 = clock()
            acc['operator'] += t1 - t0
            acc['device'] += (t2 - t1) + (t4 - t3)
            acc['master'] += t3 - t2
            acc['link'] += 0.5 * ((t5 - t4) + (t8 - t7))
            acc['slave'] += t6 - t5
            acc['tool'] += t7 - t6
        total = clock() - start
        for name, value in acc.items():
            key = 'operator_' + model if name == 'operator' else name
            if model == 'arm' or name == 'operator':
                costs[key] = 1e6 * value / steps
        costs['loop_' + model] = 1e6 * total / steps
    return costs
