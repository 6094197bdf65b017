"""What every node shares: parameter declaration and validation, QoS, diagnostics,
start-up and clean shutdown on SIGINT/SIGTERM."""

from __future__ import annotations

import faulthandler
import os
import signal
import sys
import time
from typing import Any, Callable

import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from oossim_ros import __version__

from oossim_ros.wire import topics
from oossim_ros.config.schema import (BOOL, DOUBLE, GRAPH_NAMES, INT, NODE_PARAMETERS,
                          ParameterError, known_anywhere, resolved_input_depth)
from oossim_ros.config.run_config import ros_args_sections
from oossim_ros.ros.intra_process import DdsPublisher
from oossim_ros.ros.middleware.acks import wait_acked
from oossim_ros.ros.middleware.fastdds_profile import (FASTDDS_PROFILE,  # noqa: F401
                                                       PROFILE_VARIABLES, use_fastdds_profile)
from oossim_ros.ros.middleware.qos_events import NoDefaultEventHandlers
from oossim_ros.ros.middleware.teardown import release

# Lockstep loses a step if a message is lost: reliable, with room for bursts (depth 1000
# measured no faster or safer than 100 for the loop's own readers).
LOOP_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
# A writer's history: what a reader that fell behind (a CPU-starved recorder; the loop
# never waits for it) can still have re-sent: 10 000 covers 10 s of 1 kHz steps.
WRITER_DEPTH = 10000
LATCHED_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_for(topic: topics.Topic, depth: int = 0) -> QoSProfile:
    """The topic's QoS; ``depth`` > 0 overrides the loop history depth (inputs)."""
    if topic.latched:
        return LATCHED_QOS
    if depth and depth != LOOP_QOS.depth:
        return QoSProfile(history=LOOP_QOS.history, depth=depth,
                          reliability=LOOP_QOS.reliability, durability=LOOP_QOS.durability)
    return LOOP_QOS


def writer_qos(topic: topics.Topic) -> QoSProfile:
    """The QoS the nodes publish the topic with (history ``WRITER_DEPTH``)."""
    return qos_for(topic, WRITER_DEPTH)


def _descriptor(spec) -> ParameterDescriptor:
    live = ' (live: ros2 param set takes effect at the next step)' if spec.live else ''
    d = ParameterDescriptor(description=f'{spec.description} ({spec.allowed()}){live}',
                            read_only=not spec.live)
    if spec.type == DOUBLE and spec.min is not None and spec.max is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(spec.min),
                                                     to_value=float(spec.max))]
    if spec.type == INT and spec.min is not None and spec.max is not None:
        d.integer_range = [IntegerRange(from_value=int(spec.min), to_value=int(spec.max))]
    return d


def _as_given(spec, value):
    """A value from the command line, a file or ros2 param set as it was meant
    (``Spec.as_typed``: ints taken as doubles where the parameter is a double, ``-p
    duration:=30``; a YAML boolean as the word of a string parameter's choice, ``pc_mode:
    off``); the spec validates the rest."""
    return spec.as_typed(value)


class OossimNode(NoDefaultEventHandlers, Node):
    """Base node: declares and validates its table in parameters.NODE_PARAMETERS. Its
    publishers and subscriptions have no default QoS event handlers (middleware.qos_events)."""

    def __init__(self, name: str, argv: list[str] | None = None, intra=None,
                 namespace: str | None = None):
        """``argv``: the process's command line (its ``--ros-args`` sections); ``intra``:
        the composed process's in-process delivery (``intra_process.IntraProcess``), None
        in a process of its own; ``namespace``: the node's own (the servicer's chain)."""
        super().__init__(name, namespace=namespace,
                         automatically_declare_parameters_from_overrides=False)
        self.argv = list(sys.argv if argv is None else argv)
        self.intra = intra
        self.counters: dict[str, int] = {}
        self.timing: dict[str, int] = {}   # wall-clock figures: not part of the run's data
        self.finished = False                # set to leave the spin loop (then exit_code)
        self.exit_code = 0
        self.p = self._declare(name)
        self.period_ns = int(round(self.p['control_period'] * 1e9))   # T, ns
        self._param_pub = self.create_publisher(String, topics.PARAMETERS.name, LATCHED_QOS)
        self._param_pub.publish(String(data=yaml.safe_dump(
            {'node': self.get_fully_qualified_name(), 'package_version': __version__,
             'parameters': self.p}, sort_keys=False)))
        self._diag_pub = self.publisher(DiagnosticArray, topics.DIAGNOSTICS.name,
                                        writer_qos(topics.DIAGNOSTICS))
        self._last_diag_ns: int | None = None
        self._specs = {spec.name: spec for spec in NODE_PARAMETERS[name]}
        self.pending_live: dict[str, Any] = {}   # accepted, applied at the next step
        self._changes_pub = self.publisher(String, topics.PARAMETER_CHANGES.name,
                                           writer_qos(topics.PARAMETER_CHANGES))
        # before rclpy's type check, which would refuse `ros2 param set /tdpa pc_mode off`
        # (the CLI reads the value as YAML: false) with "Wrong parameter type"
        self.add_pre_set_parameters_callback(self._as_typed)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.working = False     # set once the node computed its first step
        self.drains_until_quiet = False   # at the stop: take messages until none come
        self.create_subscription(String, topics.PARAMETERS.name, self._check_graph,
                                 LATCHED_QOS)

    def publisher(self, msg_class, name: str, qos: QoSProfile):
        """A publisher with ``publish(data, stamped=None)`` (raw CDR or a message; the
        stamped fields let an in-process reader skip decoding)."""
        if self.intra is not None:
            return self.intra.publisher(self, msg_class, name, qos)
        return DdsPublisher(self.create_publisher(msg_class, name, qos))

    def raw_subscription(self, msg_class, name: str, handler, qos: QoSProfile) -> None:
        """``handler(data, stamped=None)`` for every message (raw CDR; ``stamped``: the
        publisher's fields when it is in this process)."""
        if self.intra is not None:
            self.intra.subscription(self, msg_class, name, handler, qos)
        else:
            self.create_subscription(msg_class, name, handler, qos, raw=True)

    def _as_typed(self, params: list[Parameter]) -> list[Parameter]:
        """ros2 param set's values as the user meant them, in the parameter's declared type
        where that is unambiguous (``_as_given``): `pc_mode off` (YAML false) is the string
        'off', `delay_ms 10` (an integer) the double 10.0; validation follows."""
        out = []
        for prm in params:
            spec = self._specs.get(prm.name)
            value = prm.value
            if spec is not None and value is not None:
                try:
                    typed = Parameter(prm.name, value=_as_given(spec, value))
                except TypeError:          # not a parameter value: the type check judges
                    typed = prm
                if typed.type_ != prm.type_:
                    prm = typed
            out.append(prm)
        return out

    def _on_set_parameters(self, params) -> SetParametersResult:
        """A live change (ros2 param set): validated like a start-up value, then applied
        at the next step boundary; anything else is refused with the reason."""
        accepted = {}
        node = self.get_name()
        for prm in params:
            spec = self._specs.get(prm.name)
            if spec is None:
                return SetParametersResult(successful=False,
                                           reason=f"unknown parameter '{node}.{prm.name}'")
            if not spec.live:
                live = [s.name for s in self._specs.values() if s.live]
                return SetParametersResult(successful=False, reason=(
                    f"'{node}.{prm.name}' is read-only during a run; live: "
                    f"{', '.join(live) or 'none'}"))
            try:
                value = spec.validate(_as_given(spec, prm.value), node)
                self.check_live({**self.p, **self.pending_live, **accepted,
                                 prm.name: value}, prm.name)
            except (ParameterError, ValueError) as exc:
                return SetParametersResult(successful=False, reason=str(exc))
            accepted[prm.name] = value
        self.pending_live.update(accepted)
        return SetParametersResult(successful=True)

    def check_live(self, values: dict[str, Any], name: str) -> None:
        """Raise ValueError if ``values`` (the parameters with the change) cannot be run."""

    def apply_live(self, changes: dict[str, Any], step: int) -> dict[str, Any]:
        """Put accepted changes into effect; returns notes for the change record."""
        return {}

    def take_pending(self, step: int) -> None:
        """At a step boundary: apply the accepted live changes and record them."""
        if not self.pending_live:
            return
        changes, self.pending_live = self.pending_live, {}
        old = {k: self.p[k] for k in changes}
        self.p.update(changes)
        notes = self.apply_live(changes, step)
        record = {'node': self.get_fully_qualified_name(), 'step': step,
                  'stamp_ns': step * self.period_ns,
                  'changes': {k: {'old': old[k], 'new': v} for k, v in changes.items()},
                  **notes}
        self._changes_pub.publish(String(data=yaml.safe_dump(record, sort_keys=False)))
        self.count('parameter_changes')
        text = ', '.join(f'{k} {old[k]!r} -> {v!r}' for k, v in changes.items())
        self.get_logger().info(f'step {step}: {text}')

    def _check_graph(self, msg: String) -> None:
        """Graph-wide parameters must be the same on every node: a node that finds another
        with a different value refuses to run (exit 2) if it has not started yet."""
        try:
            other = yaml.safe_load(msg.data)
            theirs, node = other['parameters'], other['node']
        except (yaml.YAMLError, KeyError, TypeError):
            return
        if node == self.get_fully_qualified_name():
            return
        for name in sorted(GRAPH_NAMES & set(theirs) & set(self.p)):
            if theirs[name] != self.p[name]:
                text = (f"graph-wide parameter '{name}' differs: {self.get_fully_qualified_name()}"
                        f" has {self.p[name]!r}, {node} has {theirs[name]!r}")
                self.count('graph_mismatch')
                if self.working:
                    self.get_logger().error(text + ' (joined a running graph)')
                else:
                    self.get_logger().error(text + '; refusing to run')
                    self.exit_code, self.finished = 2, True
                return

    def input_qos(self, topic: topics.Topic) -> QoSProfile:
        """QoS of a loop input: history depth ``input_depth`` (resolved by the timing)."""
        return qos_for(topic, int(self.p.get('input_depth', 0)))

    def _declare(self, name: str) -> dict:
        """Declare the node's parameters from the values given on its command line and
        files, validated; a '/**' section may hold other nodes' parameters (each node
        takes what it declares), anything else unknown is refused. ``input_depth`` 0 is
        resolved by the timing."""
        overrides = self._parameter_overrides  # values given on the command line / file
        _, graph_only = ros_args_sections(self.argv, name)
        unknown = sorted(n for n in set(overrides) - {s.name for s in NODE_PARAMETERS[name]}
                         - {'use_sim_time'} if not (n in graph_only and known_anywhere(n)))
        if unknown:
            raise ParameterError(f"unknown parameter '{name}.{unknown[0]}'; {name} has: "
                                 f"{', '.join(s.name for s in NODE_PARAMETERS[name])}")
        values = {}
        for spec in NODE_PARAMETERS[name]:
            given = overrides[spec.name].value if spec.name in overrides else spec.default
            values[spec.name] = spec.validate(_as_given(spec, given), name)
        if 'input_depth' in values:
            values['input_depth'] = resolved_input_depth(values)
        for spec in NODE_PARAMETERS[name]:
            v = values[spec.name]
            self.declare_parameter(spec.name, bool(v) if spec.type == BOOL else v,
                                   _descriptor(spec), ignore_override=True)
        return values

    def on_shutdown(self) -> None:
        """Called once before the node is destroyed (override to flush or report)."""

    def refresh_counters(self) -> None:
        """Bring ``counters`` up to date before they are published (override)."""

    def count(self, key: str, n: int = 1) -> None:
        self.counters[key] = self.counters.get(key, 0) + n

    def maybe_publish_diagnostics(self, stamp_ns: int, force: bool = False) -> None:
        """Publish counters as DiagnosticArray every diagnostics_period of message time."""
        period_ns = int(self.p['diagnostics_period'] * 1e9)
        if not force and self._last_diag_ns is not None and \
                stamp_ns - self._last_diag_ns < period_ns:
            return
        self._last_diag_ns = stamp_ns
        self.refresh_counters()
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        rejected = sum(v for k, v in self.counters.items() if k.startswith('rejected'))
        status = DiagnosticStatus(level=DiagnosticStatus.OK if not rejected else
                                  DiagnosticStatus.WARN, name=self.get_name(),
                                  hardware_id='oossim_ros',
                                  message='ok' if not rejected else f'{rejected} inputs rejected')
        status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counters.items())]
        msg.status = [status]
        if self.timing:
            msg.status.append(DiagnosticStatus(
                level=DiagnosticStatus.OK, name=f'{self.get_name()}/timing',
                hardware_id='oossim_ros', message='wall-clock figures',
                values=[KeyValue(key=k, value=str(v)) for k, v in sorted(self.timing.items())]))
        self._diag_pub.publish(msg)


def make_executor(kind: str | None = None):
    """The executor ``kind`` (default: ``OOSSIM_EXECUTOR``, else events)."""
    if (kind or os.environ.get('OOSSIM_EXECUTOR', 'events')) == 'events':
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    return rclpy.executors.SingleThreadedExecutor()


def _drain(ex, seconds: float = 0.2, intra=None) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        if intra is not None and intra.bus.pending:
            intra.bus.drain()
        ex.spin_once(timeout_sec=0.01)


# A recorder stopped together with the graph (Ctrl-C in every terminal) still has a
# backlog the writers re-send while they wait for its acknowledgements (middleware.acks):
# it keeps taking messages until none came for QUIET_S, at most DRAIN_LIMIT_S.
QUIET_S, DRAIN_LIMIT_S = 0.5, 6.0
# composed: the executor (timers, services, outside messages) runs between in-process
# deliveries at least this often (a spin costs ~70 µs: not once per message)
SPIN_EVERY_S = 0.005
STOP_CHECK_S = 0.02     # a process of its own: how often its spin checks for the stop


def _drain_until_quiet(ex, nodes: list[OossimNode]) -> None:
    counted = [n for n in nodes if n.drains_until_quiet]
    if not counted:
        return
    end = time.monotonic() + DRAIN_LIMIT_S
    last, quiet_since = None, time.monotonic()
    while time.monotonic() < end:
        ex.spin_once(timeout_sec=0.02)
        now_count = sum(n.counters.get('messages', 0) for n in counted)
        if now_count != last:
            last, quiet_since = now_count, time.monotonic()
        elif time.monotonic() - quiet_since >= QUIET_S:
            return


def _spin_in_executor(ex, nodes: list[OossimNode], stop: list[int]) -> None:
    """The executor's own loop handles every ready event before it waits again (one
    wake-up for the messages that arrive together, no return to Python between them); a
    timer ends it on a signal or a finished node. (The EventsExecutor's
    spin_until_future_complete never returns without a timeout: bounded here.)"""
    from rclpy.task import Future
    done = Future()

    def check() -> None:
        if (stop or any(n.finished for n in nodes)) and not done.done():
            done.set_result(True)
    timer = nodes[0].create_timer(STOP_CHECK_S, check)
    while not done.done():
        ex.spin_until_future_complete(done, timeout_sec=0.5)
    nodes[0].destroy_timer(timer)


def _spin(ex, nodes: list[OossimNode], stop: list[int], intra=None) -> None:
    """Until a signal or a finished node; composed: in-process deliveries first, the
    executor every ``SPIN_EVERY_S`` meanwhile and whenever nothing is queued."""
    if intra is None:
        if hasattr(ex, 'spin_until_future_complete'):
            _spin_in_executor(ex, nodes, stop)
            return
        while not stop and not any(n.finished for n in nodes):
            ex.spin_once(timeout_sec=0.05)
        return
    bus, last = intra.bus, time.monotonic()
    while not stop and not any(n.finished for n in nodes):
        if bus.pending:
            bus.drain(limit=256)
            now = time.monotonic()
            if now - last < SPIN_EVERY_S:
                continue
            ex.spin_once(timeout_sec=0)
        else:
            ex.spin_once(timeout_sec=0.05)
        last = time.monotonic()


def run(*factories: Callable[..., OossimNode], executor: str | None = None,
        intra=None) -> None:
    """Create the nodes (one process, one executor; each factory called with the
    process's ``argv`` and ``intra``), spin until SIGINT/SIGTERM or a node sets
    ``finished``, then shut them down in reverse order (the recorder, created first,
    closes last) and exit with the first non-zero ``exit_code``. A parameter error exits 2
    with a message naming it. ``intra``: the composed process's in-process delivery
    (``intra_process.IntraProcess``). ``OOSSIM_EXECUTOR=events|single`` picks the
    executor; ``OOSSIM_PROFILE=DIR`` writes a cProfile of the spin loop to
    DIR/<last node>.prof."""
    use_fastdds_profile()
    rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO)
    stop: list[int] = []
    signal.signal(signal.SIGINT, lambda signum, _frame: stop.append(signum))
    signal.signal(signal.SIGTERM, lambda signum, _frame: stop.append(signum))
    faulthandler.register(signal.SIGUSR1, all_threads=True)   # stack dump of a hung node
    nodes: list[OossimNode] = []
    try:
        try:
            for factory in factories:
                nodes.append(factory(argv=sys.argv, intra=intra))
        except (ParameterError, ValueError, ParameterException) as exc:
            name = getattr(factory, '__name__', None) or factory.func.__name__
            print(f'[{name}] error: {exc}', file=sys.stderr, flush=True)
            for node in reversed(nodes):
                node.destroy_node()
            sys.exit(2)
        if intra is not None:
            intra.connect()
        ex = make_executor(executor)
        for node in nodes:
            ex.add_node(node)
            if hasattr(node, 'log_ready'):
                node.log_ready()
        profile_dir = os.environ.get('OOSSIM_PROFILE')   # cProfile of the spin loop
        profiler = None
        if profile_dir:
            import cProfile
            profiler = cProfile.Profile()
            profiler.enable()
        try:
            _spin(ex, nodes, stop, intra)
            _drain(ex, intra=intra)            # messages still in flight in this process
            if len(nodes) == 1:
                _drain_until_quiet(ex, nodes)
            if profiler is not None:
                profiler.disable()
                profiler.dump_stats(os.path.join(profile_dir, f'{nodes[-1].get_name()}.prof'))
        finally:
            for node in reversed(nodes[1:]):
                node.on_shutdown()
            if len(nodes) > 1:
                _drain(ex, intra=intra)        # their last diagnostics reach the first node
            nodes[0].on_shutdown()
            wait_acked(nodes)
            code = next((n.exit_code for n in nodes if n.exit_code), 0)
            if sys.exc_info()[1] is not None:  # the spin loop raised: never exit 0 for it
                code = 1
            release(ex, nodes, code)   # bounded exit; the nodes off the executor, destroyed
            del ex
        sys.stdout.flush()
        sys.exit(code)
    finally:
        if rclpy.ok():
            rclpy.shutdown()
