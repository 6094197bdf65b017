"""oossim-analyze: bag-replay analysis of recorded runs (energy, passivity proof, contact
events, rendering fidelity, timing; SDR for half-sine runs).

    oossim-analyze BAG [BAG ...] [--json FILE] [--plots DIR] [--compare]

Prints, per bag, its notes (truncation, missing topics and the figures they skip) and
the table; ``--compare`` adds one row per bag with the key figures. ``--json`` writes
every figure (one bag: its result; several: ``{"bags": [...]}``); ``--plots`` writes PNGs
(several bags: one sub-directory each, plus the overlays with ``--compare``).
A bad path or a file that is not a bag exits 2 with a one-line error.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import Any

PROG = 'oossim-analyze'


class UsageError(Exception):
    """A user mistake: printed as one line, exit status 2."""


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog=PROG, description='Analyse recorded oossim_ros runs (bag directories or .mcap '
        'files): energy and passivity proof, contact events, fidelity, timing.')
    ap.add_argument('bags', nargs='+', metavar='BAG', help='bag directory or .mcap file')
    ap.add_argument('--json', metavar='FILE', help='write every figure to FILE (JSON)')
    ap.add_argument('--plots', metavar='DIR', help='write PNG plots into DIR')
    ap.add_argument('--compare', action='store_true',
                    help='print a comparison table (one row per bag) and overlay plots')
    return ap


def _unique_names(results: list[dict[str, Any]]) -> list[str]:
    names, seen = [], {}
    for r in results:
        base = r.get('name') or 'bag'
        seen[base] = seen.get(base, 0) + 1
        names.append(base if seen[base] == 1 else f'{base}#{seen[base]}')
    return names


def _load(path: str) -> dict[str, Any]:
    from oossim_ros.wire.bag_reader import BagError, read_bag
    from oossim_ros.analysis.common import node_parameters, present
    from oossim_ros.analysis.report import analyze_bag, expected_topics
    try:
        bag = read_bag(path)
    except BagError as exc:
        raise UsageError(str(exc)) from None
    except OSError as exc:
        raise UsageError(f'cannot read {path}: {exc.strerror or exc}') from None
    params, _ = node_parameters(bag)
    if not any(present(bag, t) for t in expected_topics(params)):
        raise UsageError(f'{path} holds none of the oossim_ros graph topics '
                         f'(topics: {", ".join(sorted(bag.topics)) or "none"})')
    result = analyze_bag(bag)
    from oossim_ros.analysis import capture_report
    if capture_report.is_capture(bag):
        result['capture'] = capture_report.capture_figures(bag, params)
    return result


def run(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    from oossim_ros.analysis.report import compare_table, format_table, to_json
    results = [_load(p) for p in a.bags]
    names = _unique_names(results)
    blocks = []
    for name, r in zip(names, results):
        lines = [f'note: {n}' for n in r['notes']]
        lines.append(format_table(r))
        if 'capture' in r:
            from oossim_ros.analysis.capture_report import format_capture
            lines.append(format_capture(r['capture']))
        blocks.append('\n'.join(lines))
    print('\n\n'.join(blocks))
    pairs = list(zip(names, results))
    if a.compare:
        print('\n== comparison ==')
        print(compare_table(pairs))
    if a.plots:
        from oossim_ros.analysis.plots import plot_bag, plot_compare
        out = Path(a.plots)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UsageError(f'--plots {a.plots}: {exc.strerror or exc}') from None
        paths = []
        for name, r in pairs:
            where = out if len(pairs) == 1 else out / name.replace('#', '_')
            paths += plot_bag(r, where)
            if 'capture' in r:
                from oossim_ros.analysis.capture_report import plot_capture
                paths += plot_capture(r['capture'], where)
        if a.compare:
            paths += plot_compare(pairs, out)
        print(f'\nplots ({len(paths)}):')
        print('\n'.join(f'  {p}' for p in paths))
    if a.json:
        doc = to_json(results[0]) if len(results) == 1 else \
            {'bags': [dict(to_json(r), name=n) for n, r in pairs]}
        try:
            Path(a.json).write_text(json.dumps(doc, indent=1, allow_nan=False) + '\n')
        except OSError as exc:
            raise UsageError(f'--json {a.json}: {exc.strerror or exc}') from None
        print(f'\njson: {a.json}')
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        code = run(argv)
    except UsageError as exc:
        msg = ' '.join(str(exc).split())
        print(f'{PROG}: error: {msg}', file=sys.stderr)
        code = 2
    except KeyboardInterrupt:
        code = 130
    except BrokenPipeError:        # output piped into `head` & co.
        sys.stdout = open(os.devnull, 'w')
        return 0
    sys.stdout.flush()
    return code


if __name__ == '__main__':
    sys.exit(main())
