"""What the analysis sections share: topic names in a bag, the exact-stamp join, series,
the run's parameters, quaternion rotations.

Conventions (docs/design.md, the graph and its topics): every message of step k carries the
stamp k·T; series are aligned by exact stamp (first occurrence of a stamp: a lockstep
retry re-sends identical messages). Topics are named by ``oossim_ros.wire.topics`` (a
``Topic`` or a bag name); record fields by their names in ``topics.LAYOUTS``
(:func:`columns`). ``bag`` is a ``wire.bag_reader.BagData`` (or anything with its
``has``/``count``/``stamp``/``values``/``topics``/``metadata``). Pure (no ROS imports).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import yaml

from oossim_ros.wire import topics as graph_topics
from oossim_ros.config.run_config import SERVICER_CHAIN
from oossim_ros.config.schema import NODE_PARAMETERS, defaults
from oossim_ros.wire.topics import Topic
from oossim_ros.wire.bag_reader import FIXED_LAYOUT

NS_PER_S = 1e9

WRENCH_FIELDS = graph_topics.LAYOUTS[graph_topics.FT_WRENCH.type]   # fx fy fz tx ty tz
QUAT_FIELDS = ('qw', 'qx', 'qy', 'qz')   # a PoseStamped's attitude among its values() columns
# the TDPA's per-axis damping β (force axes, torque axes)
BETA_FIELDS = tuple(f for f in graph_topics.LAYOUTS[graph_topics.TDPA_RECORD.type]
                    if f.startswith('beta_'))


class MissingTopic(Exception):
    """Figures that need topics the bag does not hold (``topics`` names them)."""

    def __init__(self, topics: list[str | Topic], why: str = 'missing'):
        names = [bag_name(t) for t in topics]
        super().__init__(f"{why} {', '.join(names)}")
        self.topics = names


def run_parts(section: str, parts) -> dict[str, str]:
    """Call each ``(name, fn)`` of a section; {``section.name``: why} of the parts a
    :class:`MissingTopic` skipped."""
    skipped: dict[str, str] = {}
    for name, fn in parts:
        try:
            fn()
        except MissingTopic as exc:
            skipped[f'{section}.{name}'] = str(exc)
    return skipped


def bag_name(topic: Topic | str) -> str:
    """The absolute name a graph topic has in a bag (``'/' + topic.name``; ``/clock`` as it
    is); a string is taken as a bag name already."""
    if isinstance(topic, Topic):
        return topic.name if topic.name.startswith('/') else '/' + topic.name
    return topic


def columns(topic: Topic, *fields: str) -> list[int]:
    """Indices of ``fields`` among the ``values()`` columns of a graph topic's type
    (``bag_reader.FIXED_LAYOUT``: the names of ``topics.LAYOUTS``)."""
    layout = FIXED_LAYOUT[topic.type]
    unknown = [f for f in fields if f not in layout]
    if unknown:
        raise KeyError(f'{topic.type} has no field {", ".join(unknown)}; fields: '
                       f'{", ".join(layout)}')
    return [layout.index(f) for f in fields]


def resolve(bag: Any, topic: Topic | str) -> str:
    """The bag's name of a graph topic: ``topic`` itself, else the one namespaced topic
    ending in it (a graph run under a namespace); ``topic`` if there is none."""
    topic = bag_name(topic)
    if bag.has(topic):
        return topic
    if topic == bag_name(graph_topics.CLOCK):
        return topic
    hits = [t for t in getattr(bag, 'topics', {}) if t.endswith(topic)]
    return hits[0] if len(hits) == 1 else topic


def present(bag: Any, topic: Topic | str) -> bool:
    """The bag holds at least one message on ``topic``."""
    name = resolve(bag, topic)
    return bool(bag.has(name)) and bag.count(name) > 0


def require(bag: Any, *topics: Topic | str) -> None:
    missing = [t for t in topics if not present(bag, t)]
    if missing:
        raise MissingTopic(missing)


def first_occurrences(stamps: np.ndarray) -> np.ndarray:
    """Indices of the first message of every distinct stamp, in stamp order."""
    _, idx = np.unique(np.asarray(stamps, np.int64), return_index=True)
    return idx


def join_arrays(stamps: list[np.ndarray], values: list[np.ndarray]
                ) -> tuple[np.ndarray, list[np.ndarray]]:
    """Exact-time join: the stamps common to every series, each series' rows there."""
    firsts = [first_occurrences(s) for s in stamps]
    common = np.asarray(stamps[0], np.int64)[firsts[0]]
    for s, f in zip(stamps[1:], firsts[1:]):
        common = np.intersect1d(common, np.asarray(s, np.int64)[f], assume_unique=True)
    out = []
    for s, f, v in zip(stamps, firsts, values):
        s_u = np.asarray(s, np.int64)[f]
        pos = np.searchsorted(s_u, common)
        out.append(np.asarray(v)[f][pos])
    return common, out


def join(bag: Any, *topics: Topic | str) -> tuple[np.ndarray, list[np.ndarray]]:
    """Stamps (ns) common to ``topics`` and each topic's ``values`` there."""
    require(bag, *topics)
    names = [resolve(bag, t) for t in topics]
    stamps, vals = join_arrays([bag.stamp(t) for t in names], [bag.values(t) for t in names])
    if len(stamps) == 0:
        raise MissingTopic(list(topics), 'no common stamps in')
    return stamps, vals


def series(bag: Any, topic: Topic | str, *fields: str) -> tuple[np.ndarray, np.ndarray]:
    """(stamps ns, values) of one topic, one row per distinct stamp; with ``fields`` (a
    graph ``Topic``'s field names, :func:`columns`) only those columns, in that order."""
    s, (v,) = join(bag, topic)
    if fields:
        if not isinstance(topic, Topic):
            raise TypeError('series(..., fields) needs a topics.Topic (its type names them)')
        v = v[:, columns(topic, *fields)]
    return s, v


def seconds(stamps_ns: np.ndarray) -> np.ndarray:
    return np.asarray(stamps_ns, np.int64) / NS_PER_S


def series_min(t: np.ndarray, x: np.ndarray) -> tuple[float, float]:
    """(min of x, time of its first occurrence); NaNs if empty."""
    if len(x) == 0:
        return float('nan'), float('nan')
    k = int(np.argmin(x))
    return float(x[k]), float(t[k])


def node_parameters(bag: Any) -> tuple[dict[str, dict[str, Any]], list[str]]:
    """Every node's effective parameters (defaults overlaid with what the bag stores:
    ``oossim.run_parameters``, else ``oossim_nodes``) and notes about their source."""
    params = {node: defaults(node) for node in NODE_PARAMETERS}
    notes: list[str] = []
    meta = getattr(bag, 'metadata', {}) or {}
    stored: dict[str, dict[str, Any]] = {}
    text = (meta.get('oossim') or {}).get('run_parameters', '')
    if text:
        try:
            doc = yaml.safe_load(text) or {}
            for node, body in doc.items():
                if isinstance(body, dict):
                    stored[_section(node)] = dict(body.get('ros__parameters') or {})
        except yaml.YAMLError as exc:
            notes.append(f'run_parameters unreadable ({exc.__class__.__name__})')
    if not stored:
        for text in (meta.get('oossim_nodes') or {}).values():
            try:
                doc = yaml.safe_load(text) or {}
            except yaml.YAMLError:
                continue
            if isinstance(doc, dict) and 'node' in doc:
                stored[_section(str(doc['node']))] = dict(doc.get('parameters') or {})
    if not stored:
        notes.append('no stored run parameters: node defaults assumed')
    for node, values in stored.items():
        if node in SERVICER_CHAIN and node not in params:
            params[node] = defaults(SERVICER_CHAIN[node])
        if node in params:
            params[node].update(values)
    return params, notes


def _section(key: str) -> str:
    """A parameters-file key as its section: '/servicer/tdpa' -> 'servicer/tdpa' (the
    capture's servicer side), '/NS/tdpa' -> 'tdpa' (a namespaced run)."""
    name = key.strip('/')
    return name if name in SERVICER_CHAIN else name.rsplit('/', 1)[-1]


def control_period(params: dict[str, dict[str, Any]]) -> float:
    return float(params['robot_plant']['control_period'])


def rotation_matrices(quat_wxyz: np.ndarray) -> np.ndarray:
    """(n, 3, 3) body-to-world rotation matrices of unit quaternions (w, x, y, z)."""
    q = np.atleast_2d(np.asarray(quat_wxyz, float))
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1)], 1)
