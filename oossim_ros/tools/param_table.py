"""Print every node's parameters as Markdown tables (the README's parameter section)."""

from ..parameters import NODE_PARAMETERS


def main() -> None:
    for node, specs in NODE_PARAMETERS.items():
        print(f'**{node}**\n')
        print('| parameter | default | allowed | description |')
        print('|---|---|---|---|')
        for s in specs:
            default = s.default if s.default != '' else "''"
            print(f'| `{s.name}` | `{default}` | {s.allowed()} | {s.description} |')
        print()


if __name__ == '__main__':
    main()
