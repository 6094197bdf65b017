"""Draw one step of a bag's hall markers as a picture (matplotlib 3D).

    python -m oossim_ros.tools.draw_markers BAG [--time S] [--out PNG] [--view ELEV AZIM]
                                              [--limits X0 X1 Y0 Y1 Z0 Z1] [--title TEXT]

Reads the ``hall/markers`` topic (any namespace) of the bag with the mcap reader and its
ROS 2 decoder (the schema the bag carries), takes the frame nearest to ``--time`` (default:
the last one) and draws it with ``display.plot`` (the markers as they are in the bag: the
picture is the run's, not recomputed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from oossim_ros.display.plot import draw, from_marker


def marker_frames(bag: Path, topic_suffix: str = 'hall/markers') -> list[tuple[int, list]]:
    """[(stamp ns, [Shape, ...]), ...] of every MarkerArray on the bag's ``*hall/markers``."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    files = sorted(Path(bag).glob('*.mcap')) if Path(bag).is_dir() else [Path(bag)]
    if not files:
        raise FileNotFoundError(f'{bag}: no .mcap file')
    out = []
    with open(files[0], 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        names = [c.topic for c in reader.get_summary().channels.values()
                 if c.topic.endswith(topic_suffix)]
        for _, _, _, msg in reader.iter_decoded_messages(topics=names):
            if not msg.markers:
                continue
            s = msg.markers[0].header.stamp
            shapes = [x for x in map(from_marker, msg.markers) if x is not None]
            out.append((s.sec * 1_000_000_000 + s.nanosec, shapes))
    return sorted(out, key=lambda x: x[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='draw_markers', description=__doc__.splitlines()[0])
    ap.add_argument('bag', type=Path)
    ap.add_argument('--time', type=float, help='simulated time of the frame, s (nearest)')
    ap.add_argument('--out', type=Path, default=Path('hall.png'))
    ap.add_argument('--view', type=float, nargs=2, default=(22.0, -60.0),
                    metavar=('ELEV', 'AZIM'))
    ap.add_argument('--limits', type=float, nargs=6)
    ap.add_argument('--title', default='')
    a = ap.parse_args(argv)
    try:
        frames = marker_frames(a.bag)
    except (OSError, ValueError) as exc:
        print(f'draw_markers: error: {exc}', file=sys.stderr)
        return 2
    if not frames:
        print(f'draw_markers: error: {a.bag} has no hall/markers (display_rate 0?)',
              file=sys.stderr)
        return 2
    stamp, shapes = frames[-1] if a.time is None else min(
        frames, key=lambda f: abs(f[0] * 1e-9 - a.time))
    limits = None if a.limits is None else [tuple(a.limits[i:i + 2]) for i in (0, 2, 4)]
    a.out.parent.mkdir(parents=True, exist_ok=True)
    draw(shapes, a.out, title=a.title, view=a.view, limits=limits)
    print(f'{a.out}: {len(shapes)} markers of the frame at {stamp * 1e-9:.3f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
