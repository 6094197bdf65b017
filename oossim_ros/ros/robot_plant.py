"""robot_plant: the facility's robot carrying the mock-up; owns simulated time.

The stepping (lockstep sequential or pipelined, realtime on the wall clock with its
playout point, re-sends, watchdog, protective stop) is ``runner.plant_stepper``, the
plant ``blocks.robot.step``; this node wires the command topics, the clock ticks and the
state topics to it and gates the start on the graph being complete.
"""

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue

from oossim_ros import loop
from oossim_ros.wire import cdr, topics
from oossim_ros.wire.stamp_sync import StampSync

from oossim_ros.runner.plant_stepper import robot_stepper
from oossim_ros.ros import messages
from oossim_ros.ros.display import PlantDisplay
from oossim_ros.ros.runtime import OossimNode, qos_for, run, writer_qos
from oossim_ros.ros.middleware.startup import SETTLE_S, StartupGate



def _waited_for(p: dict) -> list[str]:
    """The nodes the plant waits for before step 0 (``wait_for_nodes``)."""
    if p['wait_for_nodes'] == 'graph':
        names = [b.node for _, b, _ in loop.graph(p['servicer']) if b.node != loop.PLANT]
        return list(dict.fromkeys(names)) + ['recorder']
    return [n.strip() for n in p['wait_for_nodes'].split(',') if n.strip()]


class RobotPlantNode(OossimNode):
    def __init__(self, argv=None, intra=None, namespace=None):
        super().__init__('robot_plant', argv, intra, namespace)
        p = self.p
        self.stepper = robot_stepper(p, self)
        self.plant = self.stepper.plant
        self.counters = self.stepper.counters
        self._sent: dict[int, list] = {}       # state -> its messages, until it is answered
        self.pubs = {port.topic.name: self.publisher(
            messages.message_class(port.topic.type), port.topic.name, writer_qos(port.topic))
            for port in loop.outputs(loop.PLANT, p)}
        self.status_pub = self.pubs.pop(topics.ROBOT_STATUS.name)
        self._frames = {port.topic: port.frame for port in loop.outputs(loop.PLANT, p)}
        self.display = PlantDisplay(self, self.plant)   # display topics (ros.display)
        # the command of a step: one topic, or (the hall) several matched by stamp
        commands = loop.plant_command(p)
        self._sync = StampSync(tuple(c.name for c in commands)) if len(commands) > 1 else None
        for c in commands:
            def on_command(data: bytes, stamped=None, c=c) -> None:
                self._on_command(data, stamped, c)
            self.raw_subscription(messages.message_class(c.type), c.name, on_command,
                                  self.input_qos(c))
        known = {t.name: t for t in loop.recorded(p['servicer'])}
        # step 0 once the graph is matched (middleware.startup); composed: every port is
        # in this process, wired before the first spin
        self._gate = None if intra is not None else StartupGate(
            self, _waited_for(p), known,
            loop.consumers(servicer=p['servicer']), qos_for(topics.RECORDER_MATCHED))
        self._startup_deadline = time.monotonic() + p['startup_timeout']
        self._ready_since = None
        self._next_wait_log = time.monotonic() + 1.0
        self._timer = self.create_timer(0.01, self._on_startup_tick)

    # --- start-up -----------------------------------------------------------------
    def _on_startup_tick(self):
        now = time.monotonic()
        if self.finished:
            return
        if self._gate is not None and not self._gate.ready():
            self._ready_since = None
            if now > self._startup_deadline:
                self.get_logger().error(f'graph incomplete after startup_timeout '
                                        f"({self.p['startup_timeout']:g} s): still waiting for "
                                        f'{self._gate.waiting_for()}')
                self._timer.cancel()
                self.exit_code, self.finished = 3, True
            elif now >= self._next_wait_log:
                self.get_logger().info(f'waiting for {self._gate.waiting_for()}')
                self._next_wait_log = now + 2.0
            return
        if self._ready_since is None:
            self._ready_since = now
        if now - self._ready_since < SETTLE_S:     # let endpoint matching settle
            return
        self._timer.cancel()
        self.working = True
        self._publish_status(0)
        cfg = self.stepper.cfg
        steps = 'until stopped' if cfg.total_steps is None else f'{cfg.total_steps} steps'
        mode = (f'lockstep, pipeline depth {self.stepper.depth}' if cfg.timing == 'lockstep'
                else 'realtime')
        self.get_logger().info(f'step 0: running {steps} of {cfg.period * 1e3:g} ms ({mode})')
        self.stepper.start(time.monotonic())
        period = 0.01 if self.p['timing'] == 'lockstep' else self.p['control_period']
        self._timer = self.create_timer(period, self._on_tick)

    def _on_tick(self):
        self.stepper.on_tick(time.monotonic())
        self.finished = self.finished or self.stepper.finished

    # --- StepperSink ------------------------------------------------------------------
    def publish_state(self, k: int) -> None:
        ns = k * self.period_ns
        out = []
        for topic, fields in self.stepper.state_outputs(k).items():
            values, frame = tuple(fields), self._frames[topic]
            out.append((self.pubs[topic.name], cdr.encode_stamped(ns, frame, values),
                        cdr.Stamped(ns, frame, values)))
        out.append((self.pubs[topics.CLOCK.name], cdr.encode_clock(ns), None))
        for pub, msg, stamped in out:
            pub.publish(msg, stamped)
        self.display.state(k)
        self._sent[k] = out
        for old in [j for j in self._sent if j < self.stepper.c]:
            del self._sent[old]

    def before_advance(self, k: int) -> None:
        self.take_pending(k)

    def apply_live(self, changes, step):
        self.plant.set_contact(self.p['contact_stiffness'], self.p['contact_damping'])
        return {}

    def resend(self, k: int) -> None:
        for pub, msg, stamped in self._sent.get(k, ()):
            pub.publish(msg, stamped)

    def step_done(self, k: int) -> None:
        for what, n in getattr(self.plant, 'limit_events', {}).items():
            self.counters[f'limit_events:{what}'] = n
        self.maybe_publish_diagnostics(k * self.period_ns)
        self.finished = self.finished or self.stepper.finished

    def status_changed(self, k: int) -> None:
        self._publish_status(k)

    def log(self, level: str, text: str) -> None:
        logger = self.get_logger()      # (rclpy binds a severity to each call site)
        if level == 'error':
            logger.error(text)
        elif level == 'warning':
            logger.warning(text)
        else:
            logger.info(text)

    # --- I/O --------------------------------------------------------------------------
    def _publish_status(self, k: int):
        st = DiagnosticStatus(name=self.get_name(), hardware_id='oossim_ros')
        s = self.stepper
        if s.stop_cause is None:
            st.level, st.message = DiagnosticStatus.OK, 'running'
        else:
            st.level = DiagnosticStatus.ERROR
            st.message = f'protective stop: {s.stop_cause}'
        st.values = [KeyValue(key='step', value=str(k)),
                     KeyValue(key='stamp_ns', value=str(k * self.period_ns)),
                     KeyValue(key='latched', value=str(s.stop_latched).lower())]
        self.status_pub.publish(st)

    def _on_command(self, data: bytes, msg: cdr.Stamped | None, topic: topics.Topic):
        if msg is None:
            try:
                msg = messages.read(data, topic.type)
            except cdr.CdrError:
                self.count('rejected_malformed')
                return
        if msg.frame_id != topics.FRAME_WORLD:
            self.count('rejected_frame')
            return
        if not messages.valid(msg.values):
            self.count('rejected_invalid')
            return
        if self._sync is None:
            self.stepper.on_command(msg.stamp_ns, msg.values, time.monotonic())
        else:
            for stamp, parts in self._sync.add(topic.name, msg.stamp_ns, msg.values):
                if parts:             # (a repeat of a step already complete: nothing)
                    self.stepper.on_command(
                        stamp, np.concatenate([parts[n] for n in self._sync.slots]),
                        time.monotonic())
        self.finished = self.finished or self.stepper.finished

    def on_shutdown(self):
        self.timing.update(self.stepper.rate_report(time.monotonic()))
        if self.stepper.started:
            t = self.timing
            self.get_logger().info(
                f"{'finished' if self.stepper.finished else 'stopped'}: {self.stepper.c} steps "
                f"in {t['wall_time_ms'] / 1e3:.1f} s ({t['steps_per_wall_second']} steps per "
                f"wall second; retries {self.counters['lockstep_retries']}, misses "
                f"{self.counters['lockstep_misses']}, held commands "
                f"{self.counters['held_commands']})")
        self.maybe_publish_diagnostics(self.stepper.k * self.period_ns, force=True)


def main():
    run(RobotPlantNode)
