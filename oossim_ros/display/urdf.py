"""The robots' URDF as a viewer takes it (``robot_description``): the description's own URDF
(the one Pinocchio builds the plant from) with visuals, a ``world`` root and link names
under the robot's prefix.

Pure (xml.etree + numpy). A link's visuals are the ``display.scene`` shapes of the MuJoCo
body of the same frame (``ft_sensor`` is the MJCF body ``mockup``; the other frames of the
descriptions have the same names in both), so ``robot_state_publisher`` + RViz draw the
robots where the markers are. The root link ``world`` holds the robot's base pose in the
hall (a fixed joint ``world-<prefix>base_link``); link names carry ``link_prefix``
(``servicer/``: the capture's two robots join in one tf tree at ``world``), joint names
do not (they match the robot's ``joint_states``).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from typing import Callable, Iterable

import numpy as np

from oossim_ros.blocks import rotation
from oossim_ros.blocks.robot.arm.description import matrix_rpy
from oossim_ros.display.scene import CUBE, CYLINDER, SPHERE, Scene

WORLD = 'world'
BASE = 'base_link'
# URDF link -> MJCF body (without the robot prefix) where the names differ
BODY_OF_LINK = {'ft_sensor': 'mockup'}


def _nums(v) -> str:
    return ' '.join(repr(float(x)) for x in np.asarray(v, float).reshape(-1))


def _origin(parent: ET.Element, pos, quat_wxyz) -> None:
    rpy = matrix_rpy(rotation.to_matrix(np.asarray(quat_wxyz, float)))
    ET.SubElement(parent, 'origin', xyz=_nums(pos), rpy=_nums(rpy))


def visual(kind: str, pos, quat, scale, color, name: str) -> ET.Element:
    """A <visual> of a scene shape (box, cylinder along z, sphere)."""
    v = ET.Element('visual', name=name)
    _origin(v, pos, quat)
    g = ET.SubElement(v, 'geometry')
    if kind == CUBE:
        ET.SubElement(g, 'box', size=_nums(scale))
    elif kind == CYLINDER:
        ET.SubElement(g, 'cylinder', radius=repr(float(scale[0]) / 2),
                      length=repr(float(scale[2])))
    elif kind == SPHERE:
        ET.SubElement(g, 'sphere', radius=repr(float(scale[0]) / 2))
    else:
        raise ValueError(f'no URDF geometry for a {kind}')
    mat = ET.SubElement(v, 'material', name='rgba_' + '_'.join(f'{c:.2f}' for c in color))
    ET.SubElement(mat, 'color', rgba=_nums(color))
    return v


def with_visuals(urdf: str, scene: Scene, body_prefix: str = '', link_prefix: str = '',
                 base=((0.0, 0.0, 0.0), np.eye(3)), extra: Iterable[str] = (),
                 massless: Iterable[str] = (), body_of: Callable[[str], str] | None = None
                 ) -> str:
    """``urdf`` (a robot rooted at ``base_link``) with the visuals of the MuJoCo bodies of
    ``scene`` named ``body_prefix`` + link name, the elements ``extra`` (URDF text of links
    and joints, e.g. a carried arm) added, the inertials of ``massless`` links removed, the
    links renamed ``link_prefix`` + name, and the root ``world`` holding ``base_link`` at
    ``base`` (position, rotation matrix): the robot's base in the hall."""
    root = ET.fromstring(urdf)
    if extra:
        for el in ET.fromstring('<robot>' + '\n'.join(extra) + '</robot>'):
            root.append(el)
    m = scene.model
    body_of = body_of or (lambda link: BODY_OF_LINK.get(link, link))
    links = root.findall('link')
    names = {link.get('name') for link in links}
    for link in links:
        name = link.get('name')
        if name in massless:
            for inertial in link.findall('inertial'):
                link.remove(inertial)
        try:
            body = m.body(body_prefix + body_of(name)).id
        except KeyError:
            body = None
        n = 0
        if body is not None:
            for kind, pos, quat, scale, color in scene.local_visuals(body):
                link.append(visual(kind, pos, quat, scale, color, f'{name}_{n}'))
                n += 1
        if name == BASE:        # the column under the first moving link
            for j in root.findall('joint'):
                if j.find('parent').get('link') == BASE and j.get('type') != 'fixed':
                    child = m.body(body_prefix + body_of(j.find('child').get('link'))).id
                    column = scene.column_of(child)
                    xyz = np.array([float(x) for x in j.find('origin').get('xyz').split()])
                    if column is not None:
                        h, d, color = column
                        link.append(visual(CYLINDER, [xyz[0], xyz[1], xyz[2] - h / 2],
                                           [1.0, 0.0, 0.0, 0.0], (d, d, h), color,
                                           f'{name}_{n}'))
    if link_prefix:
        for link in links:
            link.set('name', link_prefix + link.get('name'))
        for j in root.findall('joint'):
            for end in ('parent', 'child'):
                e = j.find(end)
                if e.get('link') in names:
                    e.set('link', link_prefix + e.get('link'))
    pos, rot = base
    root.insert(0, ET.Element('link', name=WORLD))
    joint = ET.Element('joint', name=f'{WORLD}-{link_prefix}{BASE}', type='fixed')
    ET.SubElement(joint, 'parent', link=WORLD)
    ET.SubElement(joint, 'child', link=link_prefix + BASE)
    _origin(joint, pos, rotation.from_matrix(rot))
    root.insert(1, joint)
    ET.indent(root, '  ')
    return '<?xml version="1.0"?>\n' + ET.tostring(root, encoding='unicode') + '\n'


def fixed_joint(name: str, parent: str, child: str, xyz, rpy) -> str:
    """URDF text of a fixed joint."""
    return (f'<joint name="{name}" type="fixed"><parent link="{parent}"/><child '
            f'link="{child}"/><origin xyz="{_nums(xyz)}" rpy="{_nums(rpy)}"/></joint>')


def carrier_urdf(joint_names, sensor_rpy) -> str:
    """The near-ideal carrier (``blocks.robot.carrier``): slides x, y, z, then hinges yaw (z),
    pitch (y), roll (x), all at the sensor origin S, then S (``ft_sensor``) at the initial
    attitude ``sensor_rpy`` on the roll link (``flange``)."""
    links = ['base_link', 'link_x', 'link_y', 'link_z', 'link_yaw', 'link_pitch', 'flange']
    axes = ['1 0 0', '0 1 0', '0 0 1', '0 0 1', '0 1 0', '1 0 0']
    out = ['<?xml version="1.0"?>', '<robot name="oossim_carrier">']
    out += [f'<link name="{n}"/>' for n in links + ['ft_sensor']]
    for k, (name, axis) in enumerate(zip(joint_names, axes)):
        kind, lim = ('prismatic', 100.0) if k < 3 else ('revolute', math.pi)
        out.append(f'<joint name="{name}" type="{kind}"><parent link="{links[k]}"/><child '
                   f'link="{links[k + 1]}"/><origin xyz="0 0 0" rpy="0 0 0"/><axis xyz="{axis}"/>'
                   f'<limit lower="{-lim!r}" upper="{lim!r}" effort="1e6" velocity="100"/></joint>')
    out.append(fixed_joint('flange-ft_sensor', 'flange', 'ft_sensor', (0, 0, 0), sensor_rpy))
    return '\n'.join(out + ['</robot>']) + '\n'
