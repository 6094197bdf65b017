"""robot_plant: the facility's robot carrying the mock-up; owns simulated time.

lockstep: publish the state of step k (and /clock), wait for the command stamped k,
step, repeat; a missing command is re-requested by re-sending step k, and after
``lockstep_max_retries`` the step advances with the held command (counted).
realtime: a wall-clock timer steps at 1/T with the last command received.
Protective stop: no valid command for ``watchdog_timeout`` (a node died) or a safety
limit crossed -> the mock-up is brought to rest with bounded deceleration, the cause is
logged and published on ``robot/status``; after a stale-command stop a live command
resumes the run, a safety stop is latched.
"""

import time

import numpy as np
import yaml
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from std_msgs.msg import String

from .. import cdr, rotation, topics
from ..arm_plant import ArmPlant
from ..carrier_plant import CarrierPlant
from ..push_schedule import PushSchedule
from ..safety import SafetyLimits
from ..twist_transport import com_to_sensor
from . import messages
from .runtime import OossimNode, qos_for, run, writer_qos

_TOPICS = {t.name: t for t in topics.ALL}
PLANT_KEYS = ('control_period', 'substeps', 'mockup_mass', 'mockup_com', 'mockup_size',
              'contact_enabled', 'contact_position', 'contact_stiffness', 'contact_damping',
              'initial_position', 'initial_orientation')
CARRIER_KEYS = ('servo_kp_lin', 'servo_kd_lin', 'servo_kp_rot', 'servo_kd_rot')


class RobotPlantNode(OossimNode):
    def __init__(self):
        super().__init__('robot_plant')
        p = self.p
        kw = {k: p[k] for k in PLANT_KEYS}
        kw['mockup_inertia'] = np.reshape(p['mockup_inertia'], (3, 3)).tolist()
        if p['plant'] == 'arm':
            self.plant = ArmPlant(backend=p['plant_backend'], latency_periods=p[
                'arm_latency_periods'], servo_bandwidth=p['arm_servo_bandwidth'], **kw)
        else:
            self.plant = CarrierPlant(**kw, **{k: p[k] for k in CARRIER_KEYS})
        self.pushes = PushSchedule(p['push_schedule'], p['push_profile'])
        self.limits = SafetyLimits(**{k: p[k] for k in SafetyLimits.__dataclass_fields__})
        self.stop_cause: str | None = None
        self.stop_latched = False
        self._stop_stamp = 0
        self._stop_timer = None
        self._last_command_wall = time.monotonic()
        self.push = np.zeros(6)
        self.plant.set_velocity(self._point_twist(np.asarray(p['initial_twist'])))
        self.period_ns = int(round(p['control_period'] * 1e9))
        self.total_steps = int(round(p['duration'] / p['control_period'])) or None
        self.k = 0
        self.held = np.asarray(p['initial_twist'], float)   # the command in force
        self._held_stamp: int | None = None                 # ... computed for this step
        self.started = False
        self._outputs = []
        self._sent_wall = 0.0
        self._sent_at: dict[int, float] = {}   # stamp -> wall time its state was first sent
        self._latencies: list[float] = []      # state k sent -> command k received, s
        self._ticks: list[float] = []          # realtime timer tick times
        self._retries = 0
        self.counters.update(steps=0, lockstep_retries=0, lockstep_misses=0, held_commands=0,
                             protective_stops=0, resumes=0)
        self.status_pub = self.create_publisher(DiagnosticStatus, topics.ROBOT_STATUS.name,
                                                writer_qos(topics.ROBOT_STATUS))
        pubs = {}
        for t, typ in ((topics.CLOCK, Clock), (topics.JOINT_STATES, JointState),
                       (topics.TCP_POSE, PoseStamped), (topics.TCP_TWIST, TwistStamped),
                       (topics.TCP_ACCEL, AccelStamped),
                       (topics.CONTACT_WRENCH, WrenchStamped), (topics.FT_RAW, WrenchStamped)):
            pubs[t.name] = self.create_publisher(typ, t.name, writer_qos(t))
        self.pubs = pubs
        self.latest_cmd: tuple[int, np.ndarray] | None = None
        self.create_subscription(TwistStamped, topics.TDPA_TWIST.name, self._on_command,
                                 self.input_qos(topics.TDPA_TWIST), raw=True)
        self._wait_for = [n.strip() for n in p['wait_for_nodes'].split(',') if n.strip()]
        self._recorder_matched: dict[str, int] | None = None
        self.create_subscription(String, topics.RECORDER_MATCHED.name,
                                 self._on_recorder_matched, qos_for(topics.RECORDER_MATCHED))
        self._startup_deadline = time.monotonic() + p['startup_timeout']
        self._ready_since = None
        self._timer = self.create_timer(0.01, self._on_startup_tick)

    # --- start-up -----------------------------------------------------------------
    def _graph_ready(self) -> bool:
        names = set(self.get_node_names())
        if any(n not in names for n in self._wait_for):
            return False
        if not self._wait_for:
            return True
        if not all(self.count_publishers(t.name) > 0 and self.count_subscribers(t.name) >= n
                   for t, n in topics.LOOP_CONSUMERS.items()):
            return False
        if 'recorder' not in self._wait_for:
            return True
        # the recorder takes no part in lockstep: a writer it has not matched yet would
        # leave the first steps out of the bag (seen under load: 400-500 steps)
        return self._recorder_matched is not None and not self._recorder_unmatched()

    def _recorder_unmatched(self) -> list[str]:
        """Topics with a writer the recorder could match (its type; reliable; and
        transient_local for a latched topic) that it has not matched yet."""
        out = []
        for name, n in (self._recorder_matched or {}).items():
            topic = _TOPICS.get(name)
            if topic is None:
                continue
            matchable = sum(i.topic_type == topic.type
                            and i.qos_profile.reliability == ReliabilityPolicy.RELIABLE
                            and (not topic.latched or i.qos_profile.durability ==
                                 DurabilityPolicy.TRANSIENT_LOCAL)
                            for i in self.get_publishers_info_by_topic(name))
            if n < matchable:
                out.append(name)
        return sorted(out)

    def _on_recorder_matched(self, msg: String):
        self._recorder_matched = yaml.safe_load(msg.data) or {}

    def _on_startup_tick(self):
        now = time.monotonic()
        if not self._graph_ready():
            self._ready_since = None
            if now > self._startup_deadline:
                missing = sorted(set(self._wait_for) - set(self.get_node_names()))
                unmatched = self._recorder_unmatched()
                self.get_logger().error(f'graph incomplete after startup_timeout; '
                                        f'missing nodes: {missing}; topics the recorder has '
                                        f'not matched: {unmatched}')
                self.exit_code, self.finished = 3, True
            return
        if self._ready_since is None:
            self._ready_since = now
        if now - self._ready_since < 0.3:     # let endpoint matching settle
            return
        self._timer.cancel()
        self.started = True
        self._start_wall = self._last_command_wall = time.monotonic()
        self._publish_status()
        self._publish_state()
        if self.p['timing'] == 'lockstep':
            self._timer = self.create_timer(0.01, self._on_watchdog)
        else:
            self._timer = self.create_timer(self.p['control_period'], self._on_realtime_tick)

    # --- stepping -----------------------------------------------------------------
    def _stamp(self, k: int) -> int:
        return k * self.period_ns

    def _publish_state(self):
        ns = self._stamp(self.k)
        pl = self.plant
        pos, quat = pl.tcp_pose()
        world = topics.FRAME_WORLD
        # the loop's inputs first (ft_sensor and tdpa wait for them), then the records
        out = [(self.pubs[topics.TCP_POSE.name], messages.pose_msg(pos, quat, ns, world)),
               (self.pubs[topics.TCP_TWIST.name], messages.twist_msg(pl.tcp_twist(), ns, world)),
               (self.pubs[topics.TCP_ACCEL.name],
                messages.accel_msg(pl.tcp_acceleration(), ns, world)),
               (self.pubs[topics.FT_RAW.name],
                messages.wrench_msg(pl.flange_wrench(), ns, topics.FRAME_SENSOR)),
               (self.pubs[topics.CONTACT_WRENCH.name],   # ground truth: contacts + push
                messages.wrench_msg(pl.contact_wrench_world() + self.push, ns, world)),
               (self.pubs[topics.JOINT_STATES.name],
                cdr.encode_joint_state(ns, world, pl.joint_names,
                                       pl.joint_positions().tolist(),
                                       pl.joint_velocities().tolist())),
               (self.pubs[topics.CLOCK.name], cdr.encode_clock(ns))]
        self._outputs = out
        self._resend()

    def _resend(self):
        for pub, msg in self._outputs:
            pub.publish(msg)
        self._sent_wall = time.monotonic()
        self._sent_at.setdefault(self._stamp(self.k), self._sent_wall)

    def _point_twist(self, twist_com: np.ndarray) -> np.ndarray:
        """COM twist of the mock-up -> twist of the sensor origin the plant servoes."""
        _, quat = self.plant.tcp_pose()
        return com_to_sensor(twist_com, rotation.to_matrix(quat) @ np.asarray(self.p['mockup_com']))

    # --- protective stop ------------------------------------------------------------
    def _publish_status(self):
        st = DiagnosticStatus(name=self.get_name(), hardware_id='oossim_ros')
        if self.stop_cause is None:
            st.level, st.message = DiagnosticStatus.OK, 'running'
        else:
            st.level = DiagnosticStatus.ERROR
            st.message = f'protective stop: {self.stop_cause}'
        st.values = [KeyValue(key='step', value=str(self.k)),
                     KeyValue(key='stamp_ns', value=str(self._stamp(self.k))),
                     KeyValue(key='latched', value=str(self.stop_latched).lower())]
        self.status_pub.publish(st)

    def _protective_stop(self, cause: str, latched: bool):
        self.stop_cause, self.stop_latched = cause, latched
        self._stop_stamp = self._stamp(self.k)
        self.count('protective_stops')
        self.get_logger().error(f'protective stop at step {self.k}: {cause}')
        self._publish_status()
        if not latched:     # the loop is dead: the plant steps on its own, at the run's pace
            pace = (time.monotonic() - self._start_wall) / max(self.k, 1)
            period = self.p['control_period'] if self.p['timing'] == 'realtime' else \
                max(self.p['control_period'], pace)
            self._stop_timer = self.create_timer(period, self._on_stop_tick)

    def _resume(self):
        self.get_logger().warning(f'commands are back at step {self.k}: resuming')
        if self._stop_timer is not None:
            self._stop_timer.cancel()
            self.destroy_timer(self._stop_timer)
            self._stop_timer = None
        self.stop_cause = None
        self.count('resumes')
        self._last_command_wall = time.monotonic()
        self._publish_status()
        self._resend()

    def _on_stop_tick(self):
        if not self.finished:
            self._advance(self.held)

    def _advance(self, cmd_com: np.ndarray, cmd_stamp: int | None = None):
        """Apply the command (COM twist, world) for one period and publish step k+1.
        ``cmd_stamp``: the step the command was computed for; the commanded acceleration
        is taken over the commands' own time step (realtime may skip some)."""
        T = self.p['control_period']
        dt = T
        prev = self._held_stamp
        if cmd_stamp is not None and prev is not None and cmd_stamp > prev:
            dt = max(T, (cmd_stamp - prev) * 1e-9)
        if cmd_stamp is not None:
            self._held_stamp = cmd_stamp
        if self.stop_cause is None:
            cause = self.limits.violation(cmd_com, self.held, dt, self.plant.contact_wrench_world())
            if cause is not None:
                self._protective_stop(f'safety limit: {cause}', latched=True)
        if self.stop_cause is not None:
            cmd_com = self.limits.ramp_to_rest(self.held, T)
        self.push = self.pushes.mean_over(self.k * T, T)
        self.plant.set_external_wrench(self.push)
        self.plant.step(self._point_twist(cmd_com))
        self.held = cmd_com
        self.k += 1
        self._retries = 0
        self.counters['steps'] = self.k
        for what, n in getattr(self.plant, 'limit_events', {}).items():
            self.counters[f'limit_events:{what}'] = n
        self._publish_state()
        self.maybe_publish_diagnostics(self._stamp(self.k))
        if self.total_steps is not None and self.k >= self.total_steps:
            self.finished = True

    def _rate_report(self) -> None:
        """Wall-clock figures: throughput, loop latency, realtime tick jitter (µs)."""
        wall = time.monotonic() - self._start_wall if self.started else 0.0
        self.timing['wall_time_ms'] = int(wall * 1000)
        self.timing['steps_per_wall_second'] = int(self.k / wall) if wall > 0 else 0
        if self._latencies:
            lat = np.array(self._latencies) * 1e6
            self.timing.update(loop_latency_p50_us=int(np.percentile(lat, 50)),
                               loop_latency_p99_us=int(np.percentile(lat, 99)),
                               loop_latency_max_us=int(lat.max()))
        if len(self._ticks) > 2:
            err = np.abs(np.diff(self._ticks) - self.p['control_period']) * 1e6
            self.timing.update(period_jitter_p50_us=int(np.percentile(err, 50)),
                               period_jitter_p99_us=int(np.percentile(err, 99)),
                               period_jitter_max_us=int(err.max()))

    def _on_command(self, data: bytes):
        try:
            msg = messages.read(data, TwistStamped)
        except cdr.CdrError:
            self.count('rejected_malformed')
            return
        if msg.frame_id != topics.FRAME_WORLD:
            self.count('rejected_frame')
            return
        cmd = msg.values
        if not messages.valid(cmd):
            self.count('rejected_invalid')
            return
        ns = msg.stamp_ns
        if not self.started or self.finished:
            return
        if self.stop_cause is not None and not self.stop_latched:
            if ns >= self._stop_stamp:      # the loop is alive again
                self._resume()
            return
        self._last_command_wall = time.monotonic()
        sent = self._sent_at.pop(ns, None)
        if sent is not None:
            self._latencies.append(self._last_command_wall - sent)
        if len(self._sent_at) > 1000:            # commands that never came
            for old in sorted(self._sent_at)[:-100]:
                del self._sent_at[old]
        if self.p['timing'] == 'realtime':
            if self.latest_cmd is not None and ns <= self.latest_cmd[0]:
                self.count('stale_commands')
                return
            self.latest_cmd = (ns, cmd)
            return
        if ns == self._stamp(self.k):
            self._advance(cmd, ns)
        elif ns < self._stamp(self.k):
            self.count('stale_commands')
        else:
            self.count('rejected_future')

    def _stale(self) -> bool:
        """No valid command for watchdog_timeout: start the protective stop."""
        if self.stop_cause is None and self.counters['steps'] > 0 and \
                time.monotonic() - self._last_command_wall > self.p['watchdog_timeout']:
            self._protective_stop(f"stale command: no valid {topics.TDPA_TWIST.name} for "
                                  f"{self.p['watchdog_timeout']:g} s", latched=False)
            return True
        return self.stop_cause is not None and not self.stop_latched

    def _on_watchdog(self):
        if self.finished or self._stale() or \
                time.monotonic() - self._sent_wall < self.p['lockstep_timeout']:
            return
        if self._retries < self.p['lockstep_max_retries']:
            self._retries += 1
            self.count('lockstep_retries')
            self.get_logger().warning(f'no command for step {self.k}; re-sending it')
            self._resend()
        else:
            self.count('lockstep_misses')
            self.get_logger().warning(f'step {self.k} advanced with the held command')
            self._advance(self.held)

    def _on_realtime_tick(self):
        self._ticks.append(time.monotonic())
        if self.finished or self._stale():     # a stale stop steps on its own timer
            return
        expected = self._stamp(self.k)
        if self.latest_cmd is not None and self.latest_cmd[0] == expected:
            stamp, cmd = self.latest_cmd
        else:
            stamp, cmd = (None, self.held) if self.latest_cmd is None else self.latest_cmd
            self.count('held_commands')
        self._advance(cmd, stamp)

    def on_shutdown(self):
        self._rate_report()
        self.maybe_publish_diagnostics(self._stamp(self.k), force=True)


def main():
    run(RobotPlantNode)
