"""TDPA at both ends of the bilateral channel, position–force architecture (the two-port
TDPA of Ryu and Artigas). Pure, scalar.

Ports. Master: the channel applies F_m to the device moving at v_m; the power into the
channel is P_M = −F_m·v_m. Slave: the channel commands the velocity v_s to the tool, whose
interaction force F_s (the environment on the tool) comes back and is displayed, F_m ≈ F_s;
the power into the channel is P_S = F_s·v_s. Each end splits its port power,
    E_in(k) = Σ T·max(P, 0),   E_out(k) = Σ T·max(−P, 0),
and sends E_in with every packet. The channel is passive if no end lets out more than the
other let in, observed at each end with the newest remote E_in it holds:
    W_M(k) = E_in,S(k − d_bw) − E_out,M(k) ≥ 0,    W_S(k) = E_in,M(k − d_fw) − E_out,S(k) ≥ 0
(cumulative E's: a lost or reordered packet only delays the budget B⁺ = max(W before the
step, 0); the newest packet is held).
Master, impedance-type (corrects the displayed force), F_raw = sat(F_s(rx)):
  'exact' observer: over the step the device moves at v_f + c·F_m (v_f: its velocity without
  the command, c = T/M), the step's energy T·F_m·(v_f + c·F_m) ≤ B⁺ holds for F_m in a ball;
  F_m is F_raw's projection onto it (α = 1 − the projection's scale).
  'sampled' observer: T·F_m·v_m(k) ≤ B⁺ with F_m = F_raw − α·v_m,
  α = (F_raw·v_m − B⁺/T)/‖v_m‖² (so α‖v_m‖ ≤ ‖F_raw‖); it misses T²·F_m·Δ(F)/M per step.
  Then sat again (a scaling: the output only falls).
Slave, admittance-type (corrects the commanded velocity), v_raw = v_m(rx) through the tool's
set-point filter: v_s = v_raw + s·v_dc + β·F_s, with the drift correction
  drift   v_dc = k·w·(p_m(rx) + o − (x_s + T·v_raw)), ‖v_dc‖ ≤ v_max, w = F₀/(F₀ + ‖F_s‖)
          (x_s = Σ T·v_s; o aligns both at the first packet; w fades it out in contact)
s ∈ [0, 1] is the largest share of v_dc the budget pays for (free where F_s·v_dc ≥ 0: in
free space always). β dissipates the rest D = T·(−F_s·v) − B⁺ when D > 0: standard
β = D/(T‖F_s‖²); optimal (``passivity.controller.optimal_beta``) the per-axis β ≥ 0
bringing v_s closest to v_raw + v_dc, a scalar β for what its bound leaves.
pc_mode 'off': no α, β, drift correction (observers only).
"""

from __future__ import annotations

from oossim_ros.blocks.passivity.controller import optimal_beta
from oossim_ros.blocks.telepresence import packet as pk
from oossim_ros.blocks.telepresence.haptic_device import saturate
from oossim_ros.config.blocks import BilateralTdpaConfig

PC_MODES = ('off', 'standard', 'optimal')


def _dot(a, b) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


class _Port:
    """An end's ledger and its hold of the remote's newest packet."""

    def __init__(self, config: BilateralTdpaConfig):
        self.config = config
        self.period = config.control_period
        self.mode = config.pc_mode
        self.e_in = self.e_out = 0.0
        self.remote_e_in = 0.0
        self.dissipated = 0.0
        self.received = pk.EMPTY
        self.steps = 0

    def set_mode(self, mode: str) -> None:
        if mode not in PC_MODES:
            raise ValueError(f'pc_mode must be one of {PC_MODES}, got {mode!r}')
        self.mode = mode

    @property
    def observed(self) -> float:
        """W = E_in(remote, as held) − E_out(local)."""
        return self.remote_e_in - self.e_out

    def _receive(self, rx: pk.Packet) -> bool:
        """Hold ``rx`` if it is newer; True the first time a packet is held."""
        if rx.seq > self.received.seq:
            first = self.received.seq == 0
            self.received = rx
            self.remote_e_in = rx.e_in
            return first
        return False

    def _book(self, power: float) -> None:
        if power > 0.0:
            self.e_in += self.period * power
        else:
            self.e_out -= self.period * power


class MasterTdpa(_Port):
    """``step(v_m, x_m, received, free_velocity, compliance)`` → (F_m, packet to send)."""

    def __init__(self, config: BilateralTdpaConfig):
        super().__init__(config)
        self.limit = config.force_limit
        self.exact = config.master_observer == 'exact'
        self.alpha = 0.0

    def step(self, velocity, position, received: pk.Packet, free_velocity=None,
             compliance: float = 0.0):
        """``free_velocity``, ``compliance``: the device's v_f and c ('exact' observer);
        the packet then carries the velocity over the step and the position it reaches."""
        T = self.period
        self._receive(received)
        f = saturate(self.received.force, self.limit)
        self.alpha = 0.0
        budget = max(self.remote_e_in - self.e_out, 0.0)
        on = self.mode != 'off'
        if self.exact:
            vf, c = free_velocity, compliance
            out = T * (_dot(f, vf) + c * _dot(f, f))
            if on and out > budget:
                # T·F·(v_f + cF) ≤ B  ⇔  |F − z|² ≤ B/(Tc) + |z|²,  z = −v_f/(2c)
                z = (-0.5 * vf[0] / c, -0.5 * vf[1] / c, -0.5 * vf[2] / c)
                r = (budget / (T * c) + _dot(z, z)) ** 0.5
                d = (f[0] - z[0], f[1] - z[1], f[2] - z[2])
                s = r / _dot(d, d) ** 0.5
                f = saturate((z[0] + s * d[0], z[1] + s * d[1], z[2] + s * d[2]), self.limit)
                self.alpha = 1.0 - s
                self.dissipated += out - T * (_dot(f, vf) + c * _dot(f, f))
            v = (vf[0] + c * f[0], vf[1] + c * f[1], vf[2] + c * f[2])
            position = (position[0] + T * v[0], position[1] + T * v[1], position[2] + T * v[2])
        else:
            v = velocity
            out = _dot(f, v)                  # power channel → device with the raw force
            vv = _dot(v, v)
            if on and T * out > budget and vv > 0.0:
                a = self.alpha = (out - budget / T) / vv
                f = saturate((f[0] - a * v[0], f[1] - a * v[1], f[2] - a * v[2]), self.limit)
                self.dissipated += T * (out - _dot(f, v))
        self._book(-_dot(f, v))
        tx = pk.make(self.steps + 1, self.steps * T, v, f, position, self.e_in, self.e_out)
        self.steps += 1
        return f, tx


class SlaveTdpa(_Port):
    """``step(F_s, received, velocity)`` → (v_s, packet to send); ``setpoint``
    x_s = Σ T·v_s."""

    def __init__(self, config: BilateralTdpaConfig, setpoint=(0.0, 0.0, 0.0)):
        super().__init__(config)
        self.setpoint = tuple(float(x) for x in setpoint)
        self.offset = (0.0, 0.0, 0.0)
        self.aligned = False
        self.beta = (0.0, 0.0, 0.0)
        self.correction = (0.0, 0.0, 0.0)   # s·v_dc, as applied
        self.drift = (0.0, 0.0, 0.0)        # p_m(rx) + o − (x_s + T·v_raw)
        self.saturations = 0

    def _drift_velocity(self, force, v_raw):
        """v_dc (see the module docstring)."""
        c, T = self.config, self.period
        p, o, x = self.received.position, self.offset, self.setpoint
        e = self.drift = (p[0] + o[0] - x[0] - T * v_raw[0], p[1] + o[1] - x[1] - T * v_raw[1],
                          p[2] + o[2] - x[2] - T * v_raw[2])
        if not c.drift_compensation:
            return (0.0, 0.0, 0.0)
        f0 = c.drift_contact_force
        k = c.drift_gain * f0 / (f0 + _dot(force, force) ** 0.5) if f0 > 0 else c.drift_gain
        vc = (k * e[0], k * e[1], k * e[2])
        n2 = _dot(vc, vc)
        if n2 > c.drift_speed_max * c.drift_speed_max:
            s = c.drift_speed_max / n2 ** 0.5
            vc = (vc[0] * s, vc[1] * s, vc[2] * s)
        return vc

    def step(self, force, received: pk.Packet, velocity=None):
        """``velocity``: the received velocity as the tool's set-point filter passed it
        (default: the held packet's)."""
        c, T = self.config, self.period
        if self._receive(received):
            p = received.position
            self.offset = tuple(self.setpoint[i] - p[i] for i in range(3))
            self.aligned = True
        v_raw = self.received.velocity if velocity is None else velocity
        self.beta = self.correction = (0.0, 0.0, 0.0)
        on = self.mode != 'off'
        budget = max(self.remote_e_in - self.e_out, 0.0)
        v = ideal = v_raw
        if on and self.aligned:
            vc = self._drift_velocity(force, v_raw)
            a, b = -_dot(force, v_raw), -_dot(force, vc)     # output powers
            if b <= 0.0:
                share = 1.0
            elif T * a < budget:
                share = min(1.0, (budget / T - a) / b)
            else:
                share = 0.0
            self.correction = vc_s = (vc[0] * share, vc[1] * share, vc[2] * share)
            ideal = (v_raw[0] + vc[0], v_raw[1] + vc[1], v_raw[2] + vc[2])
            v = (v_raw[0] + vc_s[0], v_raw[1] + vc_s[1], v_raw[2] + vc_s[2])
        deficit = -T * _dot(force, v) - budget
        ff = _dot(force, force)
        if on and deficit > 0.0 and ff > 0.0:
            if self.mode == 'optimal':
                error = [v[i] - ideal[i] for i in range(3)]
                beta, sat = optimal_beta(list(force), error, deficit, T, c.beta_max,
                                         c.force_epsilon)
                self.saturations += int(sat)
                rest = deficit - T * sum(beta[i] * force[i] * force[i] for i in range(3))
                if rest > 0.0:                # bound or small axes: a scalar β for the rest
                    extra = rest / (T * ff)
                    beta = [b_ + extra for b_ in beta]
            else:
                beta = [deficit / (T * ff)] * 3
            self.beta = tuple(beta)
            v = (v[0] + beta[0] * force[0], v[1] + beta[1] * force[1], v[2] + beta[2] * force[2])
            self.dissipated += T * sum(beta[i] * force[i] * force[i] for i in range(3))
        self._book(_dot(force, v))
        x = self.setpoint
        tx = pk.make(self.steps + 1, self.steps * T, v, force, x, self.e_in, self.e_out)
        self.setpoint = (x[0] + T * v[0], x[1] + T * v[1], x[2] + T * v[2])
        self.steps += 1
        return v, tx
