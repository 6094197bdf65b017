"""The robots of a MuJoCo model as primitive shapes, in the world frame, at the model's state.

Pure (numpy + mujoco, no ROS). ``Scene(model)`` lists once what is drawn and from which
of the model's objects; ``Scene.shapes(data)`` gives their poses at the state of ``data``
(after ``mj_kinematics`` or ``mj_forward``): each pose *is* the MuJoCo object's pose, so a
marker drawn from it is where the physics has the body.

* every geom (box, sphere, cylinder, capsule, ellipsoid): its primitive at its pose (the
  mock-up box, the capture's grasp bar and finger pads). The models have no meshes; a
  plane (the wall, when it takes part in contact) is a thin slab in its plane;
* every body with mass (a robot's links, the FT adapter, the LWR's links, gripper and
  fingers): its equivalent-inertia box (edges √(6·(I_j + I_k − I_i)/m) along the body's
  principal axes, at its COM: what MuJoCo's viewer shows as the inertia) — the models
  give the links no geoms; a body whose own box geom is as large is drawn by the geom;
* every hinge: a disc (short cylinder) on its axis at its anchor;
* every robot's base: a column from the floor (z = 0) up to its first body.

``Scene.local_visuals(body)`` gives the same shapes in the body's frame (the URDF's
visuals: ``display.urdf``). docs/display.md
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

# Marker types of visualization_msgs/Marker (what the ROS layer encodes)
ARROW, CUBE, SPHERE, CYLINDER, LINE_LIST, TEXT = 'arrow', 'cube', 'sphere', 'cylinder', \
    'line_list', 'text'

KUKA_ORANGE = (1.0, 0.42, 0.0, 1.0)
LWR_GREY = (0.86, 0.87, 0.89, 1.0)
DARK = (0.22, 0.22, 0.24, 1.0)
STEEL = (0.55, 0.57, 0.6, 1.0)
MOCKUP = (0.62, 0.72, 0.85, 1.0)
BAR = (0.95, 0.8, 0.1, 1.0)
WALL = (0.5, 0.5, 0.5, 0.35)
PLANE_EXTENT = (2.4, 2.4)          # m, the slab drawn for a plane geom
PLANE_THICKNESS = 0.01             # m
PLANE_CENTRE_Z = 1.2               # m, a vertical plane's slab is centred at this height


@dataclass(frozen=True)
class Shape:
    """One marker: ``kind`` (a marker type above), pose in the world (position, quaternion
    w x y z), ``scale`` (marker scale: full edges / diameters / lengths, m), RGBA colour;
    ``points`` (arrow: tail, head; line list: pairs); ``text``; ``ns`` groups a robot's
    markers, ``id`` is unique in a frame and the same in every frame."""

    ns: str
    id: int
    kind: str
    position: tuple
    quaternion: tuple
    scale: tuple
    color: tuple
    points: tuple = ()
    text: str = ''


@dataclass(frozen=True)
class _Item:
    kind: str
    source: str            # 'geom' | 'body' | 'joint' | 'column' | 'plane'
    index: int             # the geom / body / joint id
    body: int              # the body it is fixed to
    scale: tuple
    color: tuple
    ns: str
    extra: tuple = field(default=())      # column: its foot z


def _quat_of(mat) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.asarray(mat, float).reshape(9))
    return q


def _quat_z_to(vec) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_quatZ2Vec(q, np.asarray(vec, float))
    return q


def inertia_box(mass: float, inertia) -> np.ndarray:
    """Full edges of the uniform box with ``mass`` and principal moments ``inertia``."""
    i = np.asarray(inertia, float)
    return np.sqrt(np.maximum(6.0 * (i.sum() - 2.0 * i) / mass, 1e-8))


def prefix_of(name: str) -> str:
    """'client' of 'client/link_1'; '' without a prefix."""
    return name.split('/')[0] if '/' in name else ''


def _base(name: str) -> str:
    return name.split('/')[-1]


def default_color(name: str) -> tuple:
    """A colour by the object's name (without its robot prefix)."""
    n = _base(name)
    if n.startswith('link_'):
        return KUKA_ORANGE
    if n.startswith('lwr_link'):
        return LWR_GREY
    if n.startswith(('gripper', 'finger', 'pad')):
        return DARK
    if n.startswith('mockup'):
        return MOCKUP
    if n.startswith('handle'):
        return BAR
    if n == 'wall':
        return WALL
    return STEEL


class Scene:
    """What of ``model`` is drawn (see the module doc). ``hidden``: body names left out with
    their geoms and joints (the carrier's ideal links); ``ns``: the marker namespace of a
    name (default: its robot prefix, else ``default_ns``)."""

    def __init__(self, model: mujoco.MjModel, hidden=(), default_ns: str = 'robot',
                 color=default_color, first_id: int = 0):
        self.model = m = model
        hidden_ids = {m.body(n).id for n in hidden}
        items: list[_Item] = []

        def ns_of(name):
            return prefix_of(name) or default_ns

        geoms_of = {b: [g for g in range(m.ngeom) if m.geom_bodyid[g] == b] for b in range(m.nbody)}
        for b in range(1, m.nbody):
            if b in hidden_ids:
                continue
            name = m.body(b).name
            if m.body_parentid[b] == 0 and m.body_jntnum[b] and m.jnt_type[m.body_jntadr[b]] == \
                    mujoco.mjtJoint.mjJNT_HINGE and m.body_pos[b][2] > 0.05:
                items.append(_Item(CYLINDER, 'column', b, b, (0.5, 0.5, float(m.body_pos[b][2])),
                                   DARK, ns_of(name), (0.0,)))
            mass = float(m.body_mass[b])
            if mass > 1e-9:
                edges = inertia_box(mass, m.body_inertia[b])
                own = [g for g in geoms_of[b] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX]
                if not any(np.prod(2 * m.geom_size[g]) >= 0.5 * np.prod(edges) for g in own):
                    items.append(_Item(CUBE, 'body', b, b, tuple(map(float, edges)), color(name),
                                       ns_of(name)))
        for j in range(m.njnt):
            b = int(m.jnt_bodyid[j])
            if b in hidden_ids or m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                continue
            d = self._disc_diameter(b)
            items.append(_Item(CYLINDER, 'joint', j, b, (d, d, 1.2 * d), DARK,
                               ns_of(m.body(b).name)))
        for g in range(m.ngeom):
            b = int(m.geom_bodyid[g])
            if b in hidden_ids:
                continue
            name, t, size = m.geom(g).name, m.geom_type[g], m.geom_size[g]
            col = color(name) if name else color(m.body(b).name)
            if t == mujoco.mjtGeom.mjGEOM_PLANE:
                if m.geom_contype[g] or m.geom_conaffinity[g]:   # takes part in contact
                    items.append(_Item(CUBE, 'plane', g, b, (*PLANE_EXTENT, PLANE_THICKNESS),
                                       col, ns_of(name) if name else default_ns))
                continue
            scale = {mujoco.mjtGeom.mjGEOM_BOX: (CUBE, 2 * size),
                     mujoco.mjtGeom.mjGEOM_SPHERE: (SPHERE, 2 * size[[0, 0, 0]]),
                     mujoco.mjtGeom.mjGEOM_ELLIPSOID: (SPHERE, 2 * size),
                     mujoco.mjtGeom.mjGEOM_CYLINDER: (CYLINDER, 2 * size[[0, 0, 1]]),
                     # a capsule as the cylinder of its full length
                     mujoco.mjtGeom.mjGEOM_CAPSULE: (CYLINDER, np.array(
                         [2 * size[0], 2 * size[0], 2 * size[1] + 2 * size[0]]))}.get(int(t))
            if scale is None:
                continue                    # meshes, height fields: none in the models
            items.append(_Item(scale[0], 'geom', g, b, tuple(map(float, scale[1])), col,
                               ns_of(name or m.body(b).name)))
        self.items = items
        self.first_id = first_id

    def _disc_diameter(self, b: int) -> float:
        m = self.model
        mass = float(m.body_mass[b])
        if mass <= 1e-9:
            return 0.08
        edges = np.sort(inertia_box(mass, m.body_inertia[b]))
        return float(np.clip(0.9 * edges[1], 0.06, 0.32))

    def __len__(self) -> int:
        return len(self.items)

    def shapes(self, data: mujoco.MjData) -> list[Shape]:
        """The shapes at the state of ``data`` (its kinematics computed)."""
        out = []
        for n, it in enumerate(self.items):
            pos, quat = self.pose(it, data)
            out.append(Shape(it.ns, self.first_id + n, it.kind, tuple(map(float, pos)),
                             tuple(map(float, quat)), it.scale, it.color))
        return out

    def pose(self, it: _Item, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """The world pose of an item: the MuJoCo object's own (geom, body COM frame, joint
        anchor with z along the axis); a column stands below its body, a plane's slab is
        shifted within the plane to ``PLANE_CENTRE_Z``."""
        if it.source == 'geom':
            return data.geom_xpos[it.index].copy(), _quat_of(data.geom_xmat[it.index])
        if it.source == 'body':
            return data.xipos[it.index].copy(), _quat_of(data.ximat[it.index])
        if it.source == 'joint':
            return data.xanchor[it.index].copy(), _quat_z_to(data.xaxis[it.index])
        if it.source == 'column':
            top = data.xpos[it.index]
            return np.array([top[0], top[1], 0.5 * (top[2] + it.extra[0])]), np.array(
                [1.0, 0.0, 0.0, 0.0])
        # plane: the slab in the plane, centred at PLANE_CENTRE_Z where the plane is vertical
        pos, mat = data.geom_xpos[it.index], data.geom_xmat[it.index].reshape(3, 3)
        normal = mat[:, 2]
        up = np.array([0.0, 0.0, 1.0]) - normal[2] * normal
        return pos + (PLANE_CENTRE_Z - pos[2]) * up, _quat_of(mat)

    def local_visuals(self, body: int) -> list[tuple[str, np.ndarray, np.ndarray, tuple, tuple]]:
        """The items fixed to ``body`` in its frame: (kind, position, quaternion w x y z,
        scale, colour) — the same shapes as ``shapes`` (a column, fixed to the world, is
        given in the frame of the body it stands under, from that body's parent frame)."""
        m = self.model
        out = []
        for it in self.items:
            if it.body != body or it.source in ('plane', 'column'):
                continue
            if it.source == 'geom':
                pos, quat = m.geom_pos[it.index], m.geom_quat[it.index]
            elif it.source == 'body':
                pos, quat = m.body_ipos[it.index], m.body_iquat[it.index]
            else:
                pos, quat = m.jnt_pos[it.index], _quat_z_to(m.jnt_axis[it.index])
            out.append((it.kind, np.array(pos, float), np.array(quat, float), it.scale,
                        it.color))
        return out

    def column_of(self, body: int) -> tuple | None:
        """(height, diameter, colour) of the column under ``body``, if it has one."""
        for it in self.items:
            if it.source == 'column' and it.index == body:
                return it.scale[2] - it.extra[0], it.scale[0], it.color
        return None
