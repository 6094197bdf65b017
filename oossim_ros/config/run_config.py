"""Compose a run's parameters: scenario file + command-line overrides, validated. Pure.

Scenario files are standard ``ros__parameters`` YAML; the key ``/**`` applies to every
node that has the parameter. Graph-wide parameters (``schema.GRAPH``: the sample
time, the seed, the timing) are set there only, once for the whole graph. The composed
file lists every node's full effective set, so each node starts with exactly what the
bag records.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from oossim_ros.config.schema import (GRAPH, GRAPH_NAMES, NODE_PARAMETERS, ParameterError, spec_of,
                         validate_node)
from oossim_ros.loop import CHAIN, SERVICER, SERVICER_BLOCKS, SERVICER_SETTINGS

WILDCARD = '/**'


def load_scenario(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a ros__parameters file into {node or '/**': {param: value}}."""
    try:
        doc = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ParameterError(f'cannot read scenario file {path}: {exc}') from exc
    out: dict[str, dict[str, Any]] = {}
    for key, body in doc.items():
        node = key.lstrip('/') if key != WILDCARD else WILDCARD
        if not isinstance(body, dict) or 'ros__parameters' not in body:
            raise ParameterError(f"{path}: '{key}' has no ros__parameters")
        out[node] = dict(body['ros__parameters'] or {})
    return out


def parse_value(text: str) -> Any:
    """A command-line value in YAML syntax (numbers, true/false, [lists], strings)."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError:
        return text


SERVICER_CHAIN = {f'{SERVICER}/{n}': n for n in CHAIN}    # section -> block of the servicer
SERVICER_NODES = tuple(b.node for b in SERVICER_BLOCKS)     # in the capture's graph only


def block_of(section: str) -> str:
    """The block of a parameter section: ``servicer/tdpa`` -> ``tdpa``."""
    return SERVICER_CHAIN.get(section, section)


def parse_set(item: str) -> tuple[str, str, Any]:
    """'node.param=value' -> (node, param, value); unknown node or parameter raises.
    ``node`` may be a servicer-side section (``servicer/tdpa``)."""
    key, sep, text = item.partition('=')
    node, dot, name = key.partition('.')
    if not sep or not dot or not node or not name:
        raise ParameterError(f"--set expects node.param=value, got '{item}'")
    if name in GRAPH_NAMES and block_of(node) in NODE_PARAMETERS:
        raise ParameterError(f"--set {item}: '{name}' is graph-wide, the same on every node: "
                             "set it for the whole graph (--rate, --seed, --timing, or the "
                             "scenario's '/**' section), not on one node")
    if block_of(node) not in NODE_PARAMETERS:
        raise ParameterError(f"--set {item}: unknown node '{node}'; "
                             f"nodes: {', '.join(NODE_PARAMETERS)}")
    try:
        spec = spec_of(block_of(node), name)
    except KeyError:
        raise ParameterError(f"--set {item}: unknown parameter '{node}.{name}'") from None
    value = parse_value(text)
    if spec.type == 'string' and not isinstance(value, str):
        value = text
    if spec.type == 'double' and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    return node, name, value


def compose(scenario: dict[str, dict[str, Any]],
            overrides: list[tuple[str, str, Any]]) -> dict[str, dict[str, Any]]:
    """Effective, validated parameters of every node: defaults < '/**' < node < overrides
    (node '/**': the graph-wide ones). A graph-wide value set on one node is refused."""
    for node in scenario:
        if node != WILDCARD and block_of(node) not in NODE_PARAMETERS:
            raise ParameterError(f"scenario names unknown node '{node}'")
    shared = dict(scenario.get(WILDCARD, {}))
    for name in shared:
        if not any(name in {s.name for s in specs} for specs in NODE_PARAMETERS.values()):
            raise ParameterError(f"scenario '/**' sets unknown parameter '{name}'")
    for node, values in scenario.items():
        for name in GRAPH_NAMES & set(values) if node != WILDCARD else ():
            raise ParameterError(
                f"scenario sets the graph-wide '{name}' for {node} ({values[name]!r}) apart "
                f"from the graph ('/**': {shared.get(name, 'default')!r}); set it in '/**' only")
    shared.update({p: v for n, p, v in overrides if n == WILDCARD})
    graph = {s.name: s.validate(shared.get(s.name, s.default)) for s in GRAPH}
    sections = [n for n in NODE_PARAMETERS if n not in SERVICER_NODES]
    if graph['servicer']:           # the capture: the servicer's chain and arm too
        sections += list(SERVICER_CHAIN) + list(SERVICER_NODES)
    else:
        for node in list(scenario) + [n for n, _, _ in overrides]:
            if node in SERVICER_CHAIN or node in SERVICER_NODES:
                raise ParameterError(f"'{node}' is set, but the graph has no servicer side "
                                     "(the graph-wide 'servicer' is false)")
    result = {}
    for node in sections:
        block = block_of(node)
        names = {s.name for s in NODE_PARAMETERS[block]}
        values = {k: v for k, v in shared.items() if k in names}
        if graph['servicer']:
            values.update(SERVICER_SETTINGS.get(node, {}))
        values.update(scenario.get(node, {}))
        # a flag or --set of a block sets both chains' node; servicer/<block> only its own
        values.update({p: v for n, p, v in overrides if n in (block, node) and n == block})
        values.update({p: v for n, p, v in overrides if n == node and n != block})
        values.update(graph)
        result[node] = validate_node(block, values)
    return result


NAMESPACE = re.compile(r'[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*')


def check_namespace(namespace: str) -> str:
    """A graph namespace without slashes at the ends ('' : none); ParameterError if not
    a valid ROS namespace."""
    ns = namespace.strip('/')
    if ns and not NAMESPACE.fullmatch(ns):
        raise ParameterError(f"namespace '{namespace}' is not a valid ROS namespace; allowed: "
                             "names of letters, digits and _ (not starting with a digit), "
                             "separated by /")
    return ns


def to_ros_parameters(params: dict[str, dict[str, Any]], namespace: str = '') -> str:
    """The composed parameters as a ros__parameters YAML document (node keys under
    ``namespace`` if given: a file's node key matches only the node's full name)."""
    key = (lambda n: f'/{namespace}/{n}') if namespace else \
        (lambda n: f'/{n}' if n in SERVICER_CHAIN else n)
    doc = {node: {'ros__parameters': values} for node, values in params.items()}
    doc = {(key(n) if n != WILDCARD else n): v for n, v in doc.items()}
    return yaml.safe_dump(doc, sort_keys=False, default_flow_style=None)


def ros_args_sections(argv: list[str], node: str) -> tuple[set[str], set[str]]:
    """Parameter names a node's command line gives (--params-file, -p), split into those
    addressed to this node (its section, or -p) and those only to the whole graph (a
    wildcard section such as '/**'). Unreadable files are left to rcl to report."""
    own: set[str] = set()
    wildcard: set[str] = set()
    ros = False
    for i, arg in enumerate(argv):
        if arg == '--ros-args':
            ros = True
        elif arg == '--' and ros:
            ros = False
        elif ros and arg in ('-p', '--param') and i + 1 < len(argv):
            own.add(argv[i + 1].partition(':=')[0])
        elif ros and arg == '--params-file' and i + 1 < len(argv):
            try:
                doc = yaml.safe_load(Path(argv[i + 1]).read_text()) or {}
            except (OSError, yaml.YAMLError):
                continue
            for key, body in doc.items() if isinstance(doc, dict) else ():
                names = set((body or {}).get('ros__parameters') or {}) \
                    if isinstance(body, dict) else set()
                target = str(key).strip('/')
                if '*' in target:
                    wildcard |= names
                elif target.split('/')[-1] == node:
                    own |= names
    return own, wildcard - own
