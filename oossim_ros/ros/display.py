"""The display topics (docs/display.md): for viewers, at robot_plant's
``display_rate``, decimated from the loop by step count, never per step.

* ``PlantDisplay`` (robot_plant, one call per published state): each robot's
  ``robot_description`` (latched, once at start) and its ``joint_states`` every
  ``display.display_every`` steps (the state's stamp; positions, velocities, efforts of the
  plant as it is): one JointState encoding and publish per robot every ~33 steps.
* ``DisplayTap`` (recorder): the hall's ``hall/markers``, built from the records the
  recorder receives anyway (``robot/record``: the joints; ``satellite/pose``,
  ``ft_sensor/wrench``, ``tdpa/record``; the capture's servicer side and arm too) at the
  display steps, once all of a step's are in (a realtime step whose inputs never come is
  drawn with the last values after 3 display periods). So the markers add no reader to
  any loop topic and no work to the loop's processes; the recorder spends one stamp test
  per message and builds ~30 frames per simulated second (``display.markers.HallView``, its
  own copy of the plant's MuJoCo model, built from robot_plant's parameters on
  ``oossim/parameters``). The recorder records the markers as it records every topic.
"""

from __future__ import annotations

import traceback

import yaml
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from oossim_ros.display import display_every
from oossim_ros.wire import cdr, topics
from oossim_ros.ros.runtime import writer_qos

FRAME = topics.FRAME_WORLD
LATE_FRAMES = 3          # a display step still incomplete this many frames later is drawn


def _within(ns: str, topic: topics.Topic) -> str:
    return topics.within(ns, topic).name if ns else topic.name


class PlantDisplay:
    """robot_plant's display topics; ``node.pubs`` has their publishers (loop table)."""

    def __init__(self, node, plant):
        p = node.p
        self.every = display_every(p['display_rate'], p['control_period'])
        self.period_ns = node.period_ns
        self._robots = []
        if not self.every:
            return
        from oossim_ros.display.robots import display_plant, hidden_bodies, mujoco_of, robots
        from oossim_ros.display.scene import Scene
        model_plant = display_plant(p, plant)
        for r in robots(model_plant, p, Scene(mujoco_of(model_plant)[0],
                                              hidden=hidden_bodies(p)), live=plant):
            node.pubs[_within(r.ns, topics.ROBOT_DESCRIPTION)].publish(String(data=r.urdf))
            self._robots.append((node.pubs[_within(r.ns, topics.JOINT_STATES)],
                                 tuple(r.joint_names), r.state))

    def state(self, k: int) -> None:
        """State k was published: at a display step, every robot's joint state."""
        if not self.every or k % self.every:
            return
        stamp = k * self.period_ns
        for pub, names, state in self._robots:
            q, qd, tau = state()
            pub.publish(cdr.encode_joint_state(stamp, '', names, q.tolist(), qd.tolist(),
                                               tau.tolist()))


class DisplayTap:
    """The recorder's markers: told each per-step topic it records and its channel
    (``watch(topic, channel)``), then ``take(channel, stamp, data)`` each of their messages
    and ``parameters(text)`` each ``oossim/parameters`` message (robot_plant's configures
    it: its display_rate and its plant)."""

    EARLY_LIMIT = 200_000     # messages kept until robot_plant's parameters are in

    def __init__(self, node, chosen: list[str]):
        self.node = node
        self.enabled = topics.HALL_MARKERS.name in chosen
        self.pub = node.publisher(MarkerArray, topics.HALL_MARKERS.name,
                                  writer_qos(topics.HALL_MARKERS)) if self.enabled else None
        ns = node.get_namespace().rstrip('/')
        self._plant_node = f'{ns}/robot_plant'
        self._names: dict[int, str] = {}          # channel -> topic name
        self._types: dict[str, str] = {}          # topic name -> type
        self.view = None
        self.every_ns = 0
        self._early: list[tuple[int, int, bytes]] | None = []
        self._inputs: dict[str, int] = {}          # topic name -> number of fields
        self._pending: dict[int, dict] = {}        # stamp -> {topic: values}
        self._held: dict[str, object] = {}
        self._newest = -1
        self.frames = 0

    def watch(self, topic: topics.Topic, channel: int) -> None:
        self._names[channel] = topic.name
        self._types[topic.name] = topic.type

    def parameters(self, text: str) -> None:
        if not self.enabled or self.view is not None:
            return
        try:
            doc = yaml.safe_load(text)
            if doc.get('node') != self._plant_node:
                return
            p = doc['parameters']
        except (yaml.YAMLError, AttributeError, KeyError, TypeError):
            return
        every = display_every(p.get('display_rate', 0.0), p['control_period'])
        if not every:
            self._disable(None)
            return
        try:
            from oossim_ros.display.markers import HallView
            self.view = HallView(p)
        except Exception:          # the recorder records on, without markers
            self._disable(traceback.format_exc())
            return
        self.every_ns = every * int(round(p['control_period'] * 1e9))
        self._inputs = {name: len(topics.LAYOUTS[self._types[name]])
                        for name in self.view.inputs if name in self._types}
        self.node.get_logger().info(
            f'display: hall/markers every {every} steps from {", ".join(self._inputs)}')
        early, self._early = self._early, None
        for channel, stamp, data in early or ():
            self.take(channel, stamp, data)

    def _disable(self, error: str | None) -> None:
        if error:
            self.node.get_logger().error(f'display: no markers ({error.strip().splitlines()[-1]})')
            self.node.count('display_errors')
        self.enabled, self._early, self._pending, self.every_ns = False, None, {}, 0

    def take(self, channel: int, stamp: int, data: bytes) -> None:
        every = self.every_ns
        if every and stamp % every:               # (the recorder's every message: first)
            return
        if not self.enabled:
            return
        if self._early is not None:               # robot_plant's parameters not in yet
            if len(self._early) < self.EARLY_LIMIT:
                self._early.append((channel, stamp, data))
            return
        name = self._names.get(channel)
        n = self._inputs.get(name)
        if n is None:
            return
        try:
            values = cdr.decode_stamped(data, n).values
        except cdr.CdrError:
            return
        frame = self._pending.setdefault(stamp, {})
        frame[name] = values
        self._held[name] = values
        if len(frame) == len(self._inputs):
            self._emit(stamp, self._pending.pop(stamp))
        late = self._newest - LATE_FRAMES * self.every_ns
        for old in [s for s in self._pending if s < late]:
            self._emit(old, {**self._held, **self._pending.pop(old)})

    def _emit(self, stamp: int, values: dict) -> None:
        self._newest = max(self._newest, stamp)
        try:
            shapes = self.view.frame(values, stamp)
            self.pub.publish(cdr.encode_marker_array(stamp, FRAME, shapes))
            self.frames += 1
        except Exception:
            self._disable(traceback.format_exc())
