"""Display topics for viewers (issue 21): robot_description, joint_states and the hall's
markers at robot_plant's display_rate, decimated from the loop; what they show is where
the plant's MuJoCo model has the bodies, and they change no per-step byte."""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from bag_io import per_step, read_topics, stamp_ns
from conftest import ROOT, SimRun, next_domain_id, run_graph
from oossim_ros import loop
from oossim_ros.runner.plant_stepper import robot_stepper
from oossim_ros.config.run_config import WILDCARD, compose, load_scenario
from oossim_ros.config.schema import ParameterError, spec_of
from oossim_ros.display import display_every
from oossim_ros.display.markers import HallView
from oossim_ros.display.robots import mujoco_of
from oossim_ros.display.urdf import BODY_OF_LINK
from oossim_ros.wire import cdr
from oossim_ros.wire import topics as t

STEPS = 300
DISPLAY = (t.ROBOT_DESCRIPTION, t.JOINT_STATES, t.HALL_MARKERS)


def plant_params(scenario: str, **values) -> dict:
    overrides = [('robot_plant', k, v) for k, v in values.items()]
    return compose(load_scenario(ROOT / 'config' / f'{scenario}.yaml'), overrides)['robot_plant']


# --- the pure parts ---------------------------------------------------------------------------
def test_display_rate_decimates_by_step_count():
    assert display_every(30.0, 1e-3) == 33 and display_every(0.0, 1e-3) == 0
    assert display_every(1e4, 1e-3) == 1 and display_every(30.0, 4e-3) == 8
    assert spec_of('robot_plant', 'display_rate').default == 30.0


def test_display_topics_are_recorded_and_never_per_step():
    for servicer in (False, True):
        recorded = {x.name for x in loop.recorded(servicer)}
        per = {x.name for x in loop.recorded_per_step(servicer)}
        names = {x.name for x in DISPLAY}
        if servicer:
            names |= {t.within('servicer', x).name for x in DISPLAY[:2]}
        assert names <= recorded and not names & per, servicer
    assert not {x.name for x in DISPLAY} & {x.name for x in loop.PER_STEP + loop.ANY_STEP}


class _Sink:
    """The stepper's sink: at each state published, its records and the MuJoCo poses the
    plant has then (geoms, bodies' COM frames, joint anchors and axes)."""

    def __init__(self):
        self.stepper = None
        self.states: dict[int, tuple[dict, dict]] = {}

    def publish_state(self, k):
        model, data = mujoco_of(self.stepper.plant)
        poses = {name: getattr(data, name).copy() for name in
                 ('geom_xpos', 'geom_xmat', 'xipos', 'ximat', 'xanchor', 'xaxis')}
        records = {topic.name: np.array(t.floats(fields), float)
                   for topic, fields in self.stepper.state_outputs(k).items()}
        self.states[k] = (records, poses)

    def resend(self, k): ...
    def before_advance(self, k): ...
    def step_done(self, k): ...
    def status_changed(self, k): ...
    def log(self, level, text): ...


def replay(p: dict, commands: dict[int, np.ndarray], steps: int) -> _Sink:
    """The plant of ``p`` stepped on ``commands`` (step -> the command of that step), as the
    graph steps it (lockstep, its pipeline)."""
    sink = _Sink()
    sink.stepper = robot_stepper(dict(p, duration=steps * p['control_period']), sink)
    sink.stepper.start(0.0)
    for k in range(steps + 1):
        if not sink.stepper.finished:
            sink.stepper.on_command(sink.stepper.stamp(k), commands[k], 0.0)
    return sink


def _rot(quat_wxyz) -> np.ndarray:
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, np.asarray(quat_wxyz, float))
    return m.reshape(3, 3)


def assert_shapes_at_mujoco_poses(view: HallView, shapes, poses: dict) -> int:
    """Every robot shape (geom, body, joint) at the MuJoCo pose of its object (1e-9);
    returns how many were compared."""
    n = 0
    for item, s in zip(view.scene.items, shapes):
        pos, rot = np.array(s.position), _rot(s.quaternion)
        i = item.index
        if item.source == 'geom':
            ref_p, ref_r = poses['geom_xpos'][i], poses['geom_xmat'][i].reshape(3, 3)
        elif item.source == 'body':
            ref_p, ref_r = poses['xipos'][i], poses['ximat'][i].reshape(3, 3)
        elif item.source == 'joint':
            ref_p, ref_r = poses['xanchor'][i], None
            np.testing.assert_allclose(rot[:, 2], poses['xaxis'][i], atol=1e-9)
        else:
            continue
        np.testing.assert_allclose(pos, ref_p, atol=1e-9)
        if ref_r is not None:
            np.testing.assert_allclose(rot, ref_r, atol=1e-9)
        n += 1
    return n


@pytest.mark.parametrize('scenario', ['contact', 'contact_carrier', 'capture'])
def test_markers_are_where_the_plant_has_its_bodies(scenario):
    """The plant stepped 40 periods (the capture's arm moving to a target): at each state
    the markers that ``HallView`` draws from that state's records alone (a model of its
    own) are at the poses of the plant's own geoms, bodies and joints."""
    p = plant_params(scenario)
    view = HallView(p)
    if scenario == 'capture':
        arm = np.array(p['arm_initial_joints']) + np.array([0.2, -0.1, 0.1, 0.2, 0, 0.1, 0,
                                                            -0.02, -0.02])
        cmd = np.concatenate([p['initial_twist'], p['servicer_initial_twist'], arm, [1.0]])
    else:
        cmd = np.array([0.05, 0.02, 0.0, 0.0, 0.1, 0.2])
    sink = replay(p, {k: cmd for k in range(41)}, 40)
    moved = 0.0
    for k in (0, 20, 40):
        records, poses = sink.states[k]
        shapes = view.frame(records, k * 1_000_000)
        assert assert_shapes_at_mujoco_poses(view, shapes, poses) >= \
            len(view.scene.items) - 2
        moved = max(moved, float(np.abs(poses['xipos'] - sink.states[0][1]['xipos']).max()))
    assert moved > 1e-4          # the bodies moved: the comparison is of changing poses


@pytest.mark.parametrize('scenario', ['contact', 'contact_carrier', 'capture'])
def test_urdf_frames_are_the_mujoco_bodies(scenario):
    """Each robot's URDF (robot_description) parsed by Pinocchio: at random joints every
    link with a MuJoCo body of the same frame is at that body's pose in the hall's world,
    its FT-sensor link is the plant's tcp_pose (in the robot's base frame)."""
    p = plant_params(scenario)
    view = HallView(p)
    rng = np.random.default_rng(1)
    m, d = view.model, view.data
    d.qpos[:] = d.qpos + rng.uniform(-0.3, 0.3, m.nq) * (m.jnt_type[m.dof_jntid] == 3)
    mujoco.mj_kinematics(m, d)
    for robot in view.robots:
        model = pin.buildModelFromXML(robot.urdf)
        data = model.createData()
        q = np.array([d.qpos[robot.qpos[robot.joint_names.index(name)]]
                      for name in model.names[1:]])
        pin.framesForwardKinematics(model, data, q)
        prefix = f'{robot.ns}/' if robot.ns else ''
        body_prefix = prefix or ('client/' if scenario == 'capture' else '')
        compared = 0
        for fid, frame in enumerate(model.frames):
            link = frame.name[len(prefix):]
            if frame.type != pin.FrameType.BODY or not frame.name.startswith(prefix):
                continue
            try:
                b = m.body(body_prefix + BODY_OF_LINK.get(link, link)).id
            except KeyError:
                continue
            np.testing.assert_allclose(data.oMf[fid].translation, d.xpos[b], atol=1e-9)
            np.testing.assert_allclose(data.oMf[fid].rotation, d.xmat[b].reshape(3, 3),
                                       atol=1e-9)
            compared += 1
        assert compared >= (6 if scenario == 'contact_carrier' else 7)
        sensor = data.oMf[model.getFrameId(prefix + 'ft_sensor')]
        site = m.site(body_prefix + 'ft_sensor').id if scenario == 'capture' else \
            m.site('ft_sensor').id
        np.testing.assert_allclose(sensor.translation, d.site_xpos[site], atol=1e-9)


def test_marker_array_cdr_reads_back_with_rclpy_and_rosbags():
    from rclpy.serialization import deserialize_message, serialize_message
    from rosbags.typesys import Stores, get_typestore
    from visualization_msgs.msg import MarkerArray
    view = HallView(plant_params('capture'))
    shapes = view.frame({'satellite/pose': np.array([1.35, 0, 1.2, 0, 0, 0.1, 0.995]),
                         'ft_sensor/wrench': np.array([-20.0, 1, 0, 0, 0.5, 0]),
                         'tdpa/record': np.arange(11.0)}, 1_234_000_000)
    data = cdr.encode_marker_array(1_234_000_000, 'world', shapes)
    msg = deserialize_message(data, MarkerArray)
    # rclpy's bytes: the same size, the same message (its padding bytes are uninitialised)
    assert len(serialize_message(msg)) == len(data)
    assert deserialize_message(serialize_message(msg), MarkerArray) == msg
    assert [m.id for m in msg.markers] == list(range(len(shapes)))
    arrows = [m for m in msg.markers if m.type == 0 and m.ns == 'client/wrench']
    assert len(arrows) == 1 and arrows[0].points[1].x - arrows[0].points[0].x == \
        pytest.approx(-20.0 * 0.01)
    text = msg.markers[-1]
    assert text.type == 9 and 'W + E_d = 2.000e+00 J' in text.text
    rb = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data,
                                                          'visualization_msgs/msg/MarkerArray')
    assert len(rb.markers) == len(shapes) and rb.markers[3].header.frame_id == 'world'
    s = shapes[5]
    got = rb.markers[5].pose
    assert (got.position.x, got.orientation.w) == (s.position[0], s.quaternion[0])


def test_yaml_boolean_spellings_of_string_choices():
    """`pc_mode: off` in a scenario or parameters file, `--set tdpa.pc_mode=off`: YAML reads
    off as false; the parameter takes it as its choice 'off'. A boolean that spells no
    choice is still refused."""
    pc = spec_of('tdpa', 'pc_mode')
    assert pc.validate(False) == 'off' and pc.as_typed(False) == 'off'
    with pytest.raises(ParameterError, match='is not a string'):
        pc.validate(True)                 # 'on' is no choice of pc_mode
    with pytest.raises(ParameterError):
        spec_of('satellite_dynamics', 'integrator').validate(False)
    assert spec_of('robot_plant', 'duration').as_typed(30) == 30.0
    scenario = load_scenario(ROOT / 'config/contact.yaml')
    scenario['tdpa']['pc_mode'] = False                  # what `pc_mode: off` loads as
    assert compose(scenario, [])['tdpa']['pc_mode'] == 'off'
    from oossim_ros.config.run_config import parse_set
    assert parse_set('tdpa.pc_mode=off') == ('tdpa', 'pc_mode', 'off')


@pytest.mark.graph
def test_a_node_takes_pc_mode_off_from_its_parameters_file(tmp_path):
    """rcl reads `pc_mode: off` of a parameters file as a boolean: the node takes 'off'
    (the file's next bad value is what it refuses), and refuses `pc_mode: on`."""
    import shutil
    import subprocess
    exe = shutil.which('tdpa')
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    for value, refused in (('off', "'tdpa.beta_max' = -1.0"), ('on', "'tdpa.pc_mode' = True")):
        f = tmp_path / f'{value}.yaml'
        f.write_text(f'tdpa:\n  ros__parameters:\n    pc_mode: {value}\n    beta_max: -1.0\n')
        r = subprocess.run([exe, '--ros-args', '--params-file', str(f)], env=env,
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2 and refused in r.stderr, r.stderr


# --- the graph --------------------------------------------------------------------------------
def _run(tmp_path_factory, name: str, *args) -> SimRun:
    bag = tmp_path_factory.mktemp(name) / 'bag'
    env = dict(os.environ, OOSSIM_DOMAIN_ID=str(next_domain_id()))
    proc = run_graph(['--duration', STEPS / 1000, '--seed', '3', *args, '--out', bag], env, 300)
    assert proc.returncode == 0, proc.stderr
    return SimRun(proc, bag)


@pytest.fixture(scope='module')
def contact(tmp_path_factory):
    r = _run(tmp_path_factory, 'contact', '--delay-ms', '5')
    return r, read_topics(r.bag)


@pytest.fixture(scope='module')
def capture(tmp_path_factory):
    r = _run(tmp_path_factory, 'capture', '--scenario', 'capture')
    return r, read_topics(r.bag)


def by_stamp(msgs) -> dict[int, object]:
    """Messages by stamp (a MarkerArray: its markers')."""
    return {stamp_ns(m.markers[0] if hasattr(m, 'markers') else m): m for _, m, _ in msgs}


def records(data, name: str) -> dict[int, np.ndarray]:
    """A per-step topic's fields by stamp."""
    n = len(t.LAYOUTS[next(x.type for x in loop.recorded(True) if x.name == name)])
    return {stamp_ns(m): np.array(cdr.decode_stamped(raw, n).values)
            for _, m, raw in data['/' + name]}


def check_display(p: dict, data: dict, namespaces) -> None:
    every = display_every(p['display_rate'], p['control_period'])
    period_ns = int(round(p['control_period'] * 1e9))
    view = HallView(p)
    display_steps = list(range(0, STEPS + 1, every))
    # joint_states: at the display steps, the plant's joints of robot/record
    for robot in view.robots:
        ns = f'/{robot.ns}' if robot.ns else ''
        js = by_stamp(data[f'{ns}/joint_states'])
        assert sorted(js) == [k * period_ns for k in display_steps]
        rec = records(data, f'{ns}/robot/record'.lstrip('/'))
        for stamp, m in js.items():
            assert list(m.name) == robot.joint_names
            q6, qd6 = rec[stamp][6:12], rec[stamp][12:18]
            assert np.array_equal(m.position[:6], q6) and np.array_equal(m.velocity[:6], qd6)
            assert len(m.effort) == len(m.name) and np.all(np.isfinite(m.effort))
        if robot.ns:                           # the servicer: + the LWR and its fingers
            arm = records(data, 'servicer/arm/state')
            for stamp, m in js.items():
                assert np.array_equal(m.position[6:], arm[stamp][[*range(7), 14, 15]])
        # the URDF of robot_description, by Pinocchio, at the recorded joints: the TCP pose
        (urdf_msg,) = [m for _, m, _ in data[f'{ns}/robot_description']]
        model = pin.buildModelFromXML(urdf_msg.data)
        pdata = model.createData()
        tcp = records(data, f'{ns}/robot/tcp_pose'.lstrip('/'))
        p_b, r_b = robot.base
        for stamp, m in js.items():
            q = np.array([m.position[list(m.name).index(n)] for n in model.names[1:]])
            pin.framesForwardKinematics(model, pdata, q)
            o = pdata.oMf[model.getFrameId(f'{robot.ns}/ft_sensor' if robot.ns else 'ft_sensor')]
            x = tcp[stamp]
            np.testing.assert_allclose(r_b.T @ (o.translation - p_b), x[:3], atol=1e-6)
            r_tcp = _rot([x[6], x[3], x[4], x[5]])
            np.testing.assert_allclose(r_b.T @ o.rotation, r_tcp, atol=1e-6)
    # the markers: one array per display step, at the poses of the plant replayed on the
    # bag's commands (whose data equal the graph's: tested in test_graph_e2e)
    markers = by_stamp(data['/hall/markers'])
    assert sorted(markers) == [k * period_ns for k in display_steps]
    cmd_topics = [x.name for x in loop.plant_command(p)]
    cmd = {n: records(data, n) for n in cmd_topics}
    commands = {k: np.concatenate([cmd[n][k * period_ns] for n in cmd_topics])
                for k in range(STEPS + 1)}
    sink = replay(p, commands, STEPS)
    for k in display_steps:
        arr = markers[k * period_ns]
        assert all(m.header.frame_id == 'world' for m in arr.markers)
        from oossim_ros.display.plot import from_marker
        shapes = [from_marker(m) for m in arr.markers]
        assert assert_shapes_at_mujoco_poses(view, shapes, sink.states[k][1]) >= \
            len(view.scene.items) - 2
        for ns in namespaces:
            tdpa = records(data, f'{ns}tdpa/record')[k * period_ns]
            assert f'W + E_d = {tdpa[2]:.3e} J' in arr.markers[-1].text


@pytest.mark.graph
def test_display_topics_of_a_contact_run(contact):
    r, data = contact
    check_display(plant_params('contact', duration=STEPS / 1000), data, [''])
    assert r.stdout.strip().splitlines()[-1] == str(r.bag)


@pytest.mark.graph
def test_display_topics_of_a_capture_run(capture):
    _, data = capture
    check_display(plant_params('capture', duration=STEPS / 1000), data, ['', 'servicer/'])
    arr = by_stamp(data['/hall/markers'])[0]
    assert {m.ns for m in arr.markers} >= {'client', 'servicer', 'client/satellite',
                                          'servicer/satellite', 'client/wrench', 'text'}
    assert 'not grasped' in arr.markers[-1].text


@pytest.mark.graph
def test_display_changes_no_per_step_byte(tmp_path_factory, contact):
    """display_rate 0: no display message, and every per-step topic byte for byte the run's
    with the default display rate."""
    r0 = _run(tmp_path_factory, 'nodisplay', '--delay-ms', '5',
              '--set', 'robot_plant.display_rate=0')
    off = read_topics(r0.bag)
    _, on = contact
    for x in DISPLAY:
        assert not off.get('/' + x.name), x.name
    names = ['/' + x.name.lstrip('/') for x in loop.recorded_per_step()]
    assert len(names) > 10
    for name in names:
        assert per_step(off.get(name, [])) == per_step(on.get(name, [])), name


@pytest.mark.graph
def test_draw_markers_draws_a_frame_of_the_bag(contact, tmp_path):
    """The picture tool reads the bag with mcap's ROS 2 decoder (an independent reader)."""
    from oossim_ros.tools.draw_markers import main, marker_frames
    r, data = contact
    frames = marker_frames(r.bag)
    assert [s for s, _ in frames] == sorted(by_stamp(data['/hall/markers']))
    assert len(frames[0][1]) == len(data['/hall/markers'][0][1].markers)
    out = tmp_path / 'hall.png'
    assert main([str(r.bag), '--time', '0.2', '--out', str(out)]) == 0
    assert out.stat().st_size > 20_000


def test_the_foxglove_layout_plots_fields_the_bag_has():
    """config/foxglove/oossim.json: its 3D panel shows hall/markers; every plotted message
    path names a recorded topic and a field its type has (rclpy's message classes)."""
    import json
    import re
    from oossim_ros.ros.messages import message_class
    layout = json.loads((ROOT / 'config/foxglove/oossim.json').read_text())
    panels = layout['configById']
    (three_d,) = [v for k, v in panels.items() if k.startswith('3D!')]
    assert three_d['topics'] == {'/' + t.HALL_MARKERS.name: {'visible': True}}
    assert three_d['followTf'] == t.FRAME_WORLD
    types = {'/' + x.name: x.type for x in loop.recorded(True)}
    paths = [p['value'] for k, v in panels.items() if k.startswith('Plot!') for p in v['paths']]
    assert len(paths) >= 15

    def ids(layout_node):
        if isinstance(layout_node, str):
            return [layout_node]
        return ids(layout_node['first']) + ids(layout_node['second'])
    assert sorted(ids(layout['layout'])) == sorted(panels)
    for path in paths:
        topic, _, fields = path.partition('.')
        cls = message_class(types[topic])
        for field in fields.split('.'):
            name, index = re.fullmatch(r'(\w+)(?:\[(\d+)\])?', field).groups()
            kind = cls.get_fields_and_field_types()[name]
            if index is not None:
                size = re.fullmatch(r'(\w+)\[(\d+)\]', kind)
                assert size and int(index) < int(size.group(2)), path
                kind = size.group(1)
            cls = message_class(kind) if '/' in kind else None
        assert cls is None, f'{path} is not a number'
