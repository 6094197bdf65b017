"""recorder: every topic of the graph into a rosbag2-compatible MCAP bag.

Messages are stored as received (raw CDR, no decoding); log time = receive time.
The bag also holds the run's parameters (metadata record ``oossim``) and every node's
effective parameters (topic ``oossim/parameters`` and metadata ``oossim_nodes``).
"""

import time
from pathlib import Path

from rclpy.qos import QoSProfile
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from oossim_ros import __version__

from oossim_ros import loop
from oossim_ros.wire import cdr, topics
from oossim_ros.wire.bag_writer import BagWriter, default_qos
from oossim_ros.ros.display import DisplayTap
from oossim_ros.ros.messages import message_class
from oossim_ros.ros.runtime import OossimNode, qos_for, run, writer_qos
from oossim_ros.ros.middleware.startup import MatchedReport


# The recorder's reader history: a recorder starved of CPU falls behind the lockstep loop
# (which never waits for it); a sample overwritten in a full reader history is lost
# from the bag. 10 s of 1 kHz steps per topic.
RECORDER_DEPTH = 10000


def qos_dict(q: QoSProfile) -> dict:
    """The QoS in rosbag2's offered_qos_profiles form."""
    return default_qos(history=q.history.name.lower(), depth=q.depth,
                       reliability=q.reliability.name.lower(),
                       durability=q.durability.name.lower())


class RecorderNode(OossimNode):
    def __init__(self, argv=None, intra=None, namespace=None):
        super().__init__('recorder', argv, intra, namespace)
        p = self.p
        if not p['bag_dir']:
            raise ValueError("parameter 'recorder.bag_dir' is empty; allowed: a path that "
                             "does not exist yet")
        if Path(p['bag_dir']).exists():
            raise ValueError(f"parameter 'recorder.bag_dir' = {p['bag_dir']!r} already exists; "
                             "allowed: a path that does not exist yet")
        wanted = [t.strip() for t in p['topics'].split(',') if t.strip()]
        graph_topics = loop.recorded(p['servicer'])
        by_name = {t.name: t for t in graph_topics}
        unknown = [t for t in wanted if t not in by_name]
        if unknown:
            raise ValueError(f"parameter 'recorder.topics' names unknown topic {unknown[0]!r}; "
                             f"allowed: {', '.join(by_name)}")
        chosen = [by_name[t] for t in wanted] if wanted else graph_topics
        self.writer = BagWriter(p['bag_dir'], flush_interval_s=p['flush_interval'])
        run_params = ''
        if p['run_parameters_file']:
            run_params = Path(p['run_parameters_file']).read_text()
        self.writer.add_metadata('oossim', {
            'package_version': __version__, 'scenario': p['scenario'], 'seed': str(p['seed']),
            'run_parameters': run_params, 'created_unix_ns': str(time.time_ns())})
        self.node_parameters: list[str] = []
        self._subs: dict[str, object] = {}     # relative topic name -> subscription
        self.display = DisplayTap(self, [t.name for t in chosen])   # hall/markers (ros.display)
        per_step = {x.name for x in loop.recorded_per_step(p['servicer'])}
        self._last_stamp: dict[int, int] = {}  # per-step channel -> newest stamp recorded
        for t in chosen:
            resolved = self.resolve_topic_name(t.name)
            offered = qos_dict(writer_qos(t))     # what the nodes' writers offer
            channel = self.writer.add_topic(resolved, t.type, [offered])
            if t.name.endswith(topics.PARAMETERS.name) and t.type == topics.PARAMETERS.type:
                callback = lambda data, _s=None, ch=channel: self._on_parameters(ch, data)  # noqa: E731
            elif t.name in per_step:
                self._last_stamp[channel] = -1
                self.display.watch(t, channel)
                callback = self._step_handler(channel)
            else:
                callback = lambda data, _s=None, ch=channel: self._write(ch, data)  # noqa: E731
            qos = qos_for(t, depth=RECORDER_DEPTH)
            if intra is not None:      # composed: in-process (intra_process), or DDS
                self.raw_subscription(message_class(t.type), t.name, callback, qos)
            else:                      # (the callback takes the raw message alone)
                self._subs[t.name] = self.create_subscription(
                    message_class(t.type), t.name, callback, qos, raw=True)
        self.counters.update(messages=0, repeats_dropped=0)
        self.drains_until_quiet = True
        self.get_logger().info(f"recording {len(chosen)} topics into {p['bag_dir']}")
        # recorder/matched, which the plant waits for before step 0 (middleware.startup;
        # composed: the plant's ports are in this process and need no report)
        if intra is None:
            self._matched_report = MatchedReport(self, self._subs,
                                                 qos_for(topics.RECORDER_MATCHED))
        # chunks also reach the disk while no message arrives
        self.create_timer(p['flush_interval'], self.writer.flush)

    def _write(self, channel: int, data: bytes) -> None:
        now = time.time_ns()
        self.writer.write(channel, data, now, now)
        self.counters['messages'] += 1

    def _step_handler(self, channel: int):
        """The handler of a per-step topic's messages: a stamp not newer than the last
        recorded is a re-sent step (lockstep retry) and is left out, so every step is in
        the bag once (one function per channel: the recorder's hot path)."""
        write, counters, take = self.writer.write, self.counters, self.display.take
        last = self._last_stamp
        stamp_of, error, clock = cdr.stamp_of, cdr.CdrError, time.time_ns

        def handle(data: bytes, stamped=None) -> None:
            if stamped is not None:
                stamp = stamped.stamp_ns
            else:
                try:
                    stamp = stamp_of(data)
                except error:
                    stamp = None
            if stamp is not None:
                if stamp <= last[channel]:
                    counters['repeats_dropped'] += 1
                    return
                last[channel] = stamp
            now = clock()
            write(channel, data, now, now)
            counters['messages'] += 1
            if stamp is not None:
                take(channel, stamp, data)
        return handle

    def _on_parameters(self, channel: int, data: bytes) -> None:
        self._write(channel, data)
        self.node_parameters.append(deserialize_message(data, String).data)
        self.display.parameters(self.node_parameters[-1])

    def on_shutdown(self):
        self.writer.add_metadata('oossim_recorder', {k: str(v) for k, v in self.counters.items()})
        if self.node_parameters:
            self.writer.add_metadata('oossim_nodes', {
                f'node_{i}': text for i, text in enumerate(self.node_parameters)})
        self.writer.close()
        self.get_logger().info(f"bag closed: {self.p['bag_dir']} "
                               f"({self.counters['messages']} messages)")


def main():
    run(RecorderNode)
