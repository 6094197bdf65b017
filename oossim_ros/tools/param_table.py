"""Print every node's parameters as Markdown tables (the README's parameter section):
the graph-wide ones once, then each node's own; `live` marks those ros2 param set may
change during a run."""

from oossim_ros.config.schema import GRAPH, GRAPH_NAMES, NODE_PARAMETERS


def _table(specs) -> list[str]:
    out = ['| parameter | default | allowed | live | description |', '|---|---|---|---|---|']
    for s in specs:
        default = s.default if s.default != '' else "''"
        out.append(f"| `{s.name}` | `{default}` | {s.allowed().replace('|', chr(92) + '|')} | {'yes' if s.live else ''} "
                   f'| {s.description} |')
    return out


def main() -> None:
    print('**graph-wide** (every node; set once: `/**` in a scenario, `--rate`, `--seed`, '
          '`--timing`)\n')
    print('\n'.join(_table(GRAPH)) + '\n')
    for node, specs in NODE_PARAMETERS.items():
        print(f'**{node}**\n')
        print('\n'.join(_table([s for s in specs if s.name not in GRAPH_NAMES])) + '\n')


if __name__ == '__main__':
    main()
