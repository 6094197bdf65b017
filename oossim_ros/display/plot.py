"""One step's markers drawn with matplotlib (3D): boxes, cylinders, spheres as shaded
polygons, arrows as lines with heads, texts as titles. Pure (numpy + matplotlib).

``draw(shapes, path)``: ``shapes`` are ``display.scene.Shape`` or anything with the same
fields (a decoded ``visualization_msgs/Marker`` is turned into one by ``from_marker``).
"""

from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.display.scene import ARROW, CUBE, CYLINDER, LINE_LIST, SPHERE, TEXT, Shape

KIND_OF_TYPE = {0: ARROW, 1: CUBE, 2: SPHERE, 3: CYLINDER, 5: LINE_LIST, 9: TEXT}


def from_marker(m) -> Shape | None:
    """A decoded visualization_msgs/Marker (rosbags, mcap_ros2, rclpy) as a Shape; None for
    a type not drawn here."""
    kind = KIND_OF_TYPE.get(int(m.type))
    if kind is None:
        return None
    p, q, s, c = m.pose.position, m.pose.orientation, m.scale, m.color
    return Shape(m.ns, int(m.id), kind, (p.x, p.y, p.z), (q.w, q.x, q.y, q.z), (s.x, s.y, s.z),
                 (c.r, c.g, c.b, c.a), tuple((pt.x, pt.y, pt.z) for pt in m.points), m.text)


def _box_faces(size) -> list[np.ndarray]:
    h = np.asarray(size, float) / 2
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * h
    faces = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [corners[list(f)] for f in faces]


def _cylinder_faces(scale, n: int = 20) -> list[np.ndarray]:
    a = np.linspace(0, 2 * np.pi, n + 1)[:-1]
    rx, ry, hz = scale[0] / 2, scale[1] / 2, scale[2] / 2
    ring = np.stack([rx * np.cos(a), ry * np.sin(a)], axis=1)
    bottom = np.column_stack([ring, np.full(n, -hz)])
    top = np.column_stack([ring, np.full(n, hz)])
    sides = [np.array([bottom[i], bottom[(i + 1) % n], top[(i + 1) % n], top[i]])
             for i in range(n)]
    return sides + [bottom, top]


def _sphere_faces(scale, n: int = 10) -> list[np.ndarray]:
    u = np.linspace(0, 2 * np.pi, 2 * n + 1)
    v = np.linspace(0, np.pi, n + 1)
    r = np.asarray(scale, float) / 2
    pts = np.stack([np.outer(np.cos(u), np.sin(v)) * r[0], np.outer(np.sin(u), np.sin(v)) * r[1],
                    np.outer(np.ones_like(u), np.cos(v)) * r[2]], axis=-1)
    return [np.array([pts[i, j], pts[i + 1, j], pts[i + 1, j + 1], pts[i, j + 1]])
            for i in range(2 * n) for j in range(n)]


def faces(shape: Shape) -> list[np.ndarray]:
    """The shape's polygons in the world (boxes, cylinders, spheres)."""
    local = {CUBE: _box_faces, CYLINDER: _cylinder_faces, SPHERE: _sphere_faces}[shape.kind](
        shape.scale)
    r = rotation.to_matrix(np.asarray(shape.quaternion, float))
    p = np.asarray(shape.position, float)
    return [f @ r.T + p for f in local]


def draw(shapes: Iterable[Shape], path, *, title: str = '', view: Sequence[float] = (22, -60),
         limits=None, size=(9, 7), dpi: int = 110) -> None:
    """The shapes as a PNG at ``path`` (camera elevation, azimuth ``view``; ``limits``:
    ((x0, x1), (y0, y1), (z0, z1)), default: around the shapes, equal axes)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    shapes = list(shapes)
    if limits is not None:          # mplot3d does not clip: leave out what lies outside
        lo = np.array([a for a, _ in limits]) - 0.05
        hi = np.array([b for _, b in limits]) + 0.05
        shapes = [s for s in shapes if s.kind == TEXT or
                  np.all((lo <= np.asarray(s.position)) & (np.asarray(s.position) <= hi))]
    fig = plt.figure(figsize=size)
    ax = fig.add_subplot(projection='3d')
    ax.computed_zorder = False      # the floor below everything, arrows above the bodies
    polys, colors, texts, pts = [], [], [], []
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    for s in shapes:
        if s.kind in (CUBE, CYLINDER, SPHERE):
            for f in faces(s):
                n = np.cross(f[1] - f[0], f[2] - f[0])
                nn = np.linalg.norm(n)
                shade = 0.55 + 0.45 * abs(float(n @ light) / nn) if nn > 0 else 1.0
                polys.append(f)
                colors.append((*[min(1.0, c * shade) for c in s.color[:3]], s.color[3]))
                pts.append(f)
        elif s.kind == ARROW and len(s.points) == 2:
            a, b = (np.asarray(x, float) for x in s.points)
            if np.linalg.norm(b - a) > 1e-4:
                ax.quiver(*a, *(b - a), color=s.color[:3], linewidth=2.5, arrow_length_ratio=0.25,
                          zorder=3)
                pts.append(np.array([a, b]))
        elif s.kind == TEXT:
            texts.append(s.text)
    ax.add_collection3d(Poly3DCollection(polys, facecolors=colors, edgecolors=(0, 0, 0, 0.15),
                                         linewidths=0.3, zorder=2))
    allp = np.concatenate([p.reshape(-1, 3) for p in pts]) if pts else np.zeros((1, 3))
    if limits is None:
        lo, hi = allp.min(axis=0), allp.max(axis=0)
        lo[2] = 0.0
        c, half = (lo + hi) / 2, float(np.max(hi - lo)) / 2 + 0.1
        limits = [(c[i] - half, c[i] + half) for i in range(3)]
        limits[2] = (0.0, 2 * half)
    ax.set_xlim(*limits[0])
    ax.set_ylim(*limits[1])
    ax.set_zlim(*limits[2])
    ax.set_box_aspect([b - a for a, b in limits])
    floor = np.array([[limits[0][0], limits[1][0], 0], [limits[0][1], limits[1][0], 0],
                      [limits[0][1], limits[1][1], 0], [limits[0][0], limits[1][1], 0]])
    if limits[2][0] <= 0.0:
        ax.add_collection3d(Poly3DCollection([floor], facecolors=(0.85, 0.85, 0.85, 0.4),
                                             zorder=1))
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    ax.view_init(*view)
    heading = '\n'.join(x for x in [title, *texts] if x)
    ax.set_title(heading, fontsize=9, loc='left', family='monospace')
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
