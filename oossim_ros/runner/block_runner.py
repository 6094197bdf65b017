"""A block of the loop table around its pure step object: the inputs of a group matched
by stamp (``wire.stamp_sync``), the group's step computed once per stamp, a re-sent step
answered from cache. Pure: the nodes (``ros.step_node``), the composed process and the
pure loop (``runner.pure_loop``) all step their blocks through it.

The step object has ``step(k, inputs)`` for the group 'step' and ``step_<group>`` for
any other; inputs by the port's topic name (a pose's attitude as w, x, y, z for
``value='attitude'``), outputs {Topic: fields in LAYOUTS order}; ``counters()`` its own.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, NamedTuple

from oossim_ros import loop
from oossim_ros.wire.stamp_sync import REMEMBERED, StampSync
from oossim_ros.wire.topics import Topic

NOTHING: tuple = ()


class Done(NamedTuple):
    """A step of a group: its outputs; ``repeat``: answered from cache (a re-send)."""
    stamp: int
    outputs: Mapping[Topic, Any]
    repeat: bool
    main: bool          # of the group 'step' (the node's diagnostics follow its steps)


@dataclass
class _Group:
    name: str
    compute: Callable[[int, dict], dict]
    slots: list[str] = field(default_factory=list)
    sync: StampSync | None = None
    cache: dict[int, Mapping[Topic, Any]] = field(default_factory=dict)


def _attitude(f):
    """PoseStamped fields (x y z qx qy qz qw) -> attitude w, x, y, z."""
    return (f[6], f[3], f[4], f[5])


class BlockRunner:
    """``node``: the block's name in ``loop.BLOCKS``; ``params``: its validated
    parameters (they decide the ports present); ``logic``: its step object."""

    def __init__(self, node: str, params: Mapping[str, Any], logic: Any, period_ns: int):
        self.node, self.logic, self.period_ns = node, logic, period_ns
        self.outputs = loop.outputs(node, params)
        self.inputs = [p for p in loop.inputs(node, params) if p.group]
        self.side_inputs = [p for p in loop.inputs(node, params) if not p.group]
        self._groups: dict[str, _Group] = {}
        self._slot: dict[str, tuple[_Group, bool]] = {}
        for port in self.inputs:
            g = self._groups.get(port.group)
            if g is None:
                fn = getattr(logic, 'step' if port.group == 'step' else f'step_{port.group}')
                g = self._groups[port.group] = _Group(port.group, fn)
            g.slots.append(port.topic.name)
            self._slot[port.topic.name] = (g, port.value == 'attitude')
        for g in self._groups.values():
            g.sync = StampSync(tuple(g.slots))
        self.before_step: Callable[[int], None] | None = None   # e.g. live parameters
        self.duplicates = 0

    def offer(self, name: str, stamp: int, values) -> tuple[Done, ...] | list[Done]:
        """One input (the port's topic name, its stamp in ns, its fields): the steps it
        completes (usually none or one)."""
        g, attitude = self._slot[name]
        done = g.sync.add(name, stamp, _attitude(values) if attitude else values)
        if not done:
            return NOTHING
        out = []
        for s, vals in done:
            if vals:
                if self.before_step is not None:
                    self.before_step(s)
                res = g.cache[s] = g.compute(s // self.period_ns, vals)
                if len(g.cache) > REMEMBERED:
                    del g.cache[next(iter(g.cache))]
                out.append(Done(s, res, False, g.name == 'step'))
            else:                       # the whole step again: answer it from cache, once
                self.duplicates += 1
                out.append(Done(s, g.cache.get(s, {}), True, g.name == 'step'))
        return out

    @property
    def last_stamp(self) -> int | None:
        last = [g.sync.last_stamp for g in self._groups.values() if g.sync.last_stamp is not None]
        return max(last) if last else None

    def counters(self) -> dict[str, int]:
        """The runner's counters and the step object's."""
        out = {'stale_inputs': sum(g.sync.stale for g in self._groups.values())}
        if self.duplicates:
            out['duplicates'] = self.duplicates
        own = getattr(self.logic, 'counters', None)
        if own is not None:
            out.update(own())
        return out
