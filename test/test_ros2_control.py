"""fjr_sim.ros2_control: the URDF and controllers.yaml a real arm's ros2_control setup loads.

References: the rules of ros2_control's and ros2_controllers' Jazzy sources, implemented
independently in test/reference/ros2_control_rules.py (each citing its file and function);
urdfdom's own parser (Pinocchio 4.1 builds its models with it) and urdfdom_py; Pinocchio's CRBA
and generalized gravity on the original URDF for the arm's dynamics (tolerance 1e-12, absolute:
the rotor links are massless, so only rounding may differ); the planar arm's analytic inverse
kinematics for the mock's start. Tests that refuse input check exit code 2, the message and
that nothing was written.
"""

import math
import os
from pathlib import Path
import subprocess
import sys
import xml.etree.ElementTree as ET

import numpy as np
from numpy.testing import assert_allclose
import pinocchio as pin
import pytest
from reference import ros2_control_rules as rules
from urdf_parser_py.urdf import URDF
import yaml

from fjr_sim import ros2_control
from fjr_sim.params import ConfigError, load_config
from fjr_sim.robot import robot_chain
from fjr_sim.state import rotor_names
from fjr_sim.topics import COMMAND_TOPIC, STATE_TOPIC
from fjr_sim.urdf import UrdfError, chain_from_text

REPO = Path(__file__).resolve().parent.parent
PRESETS = ('paper', 'planar3_vertical', 'puma560')
SEED = 16  # issue 16
STATES = 25  # seeded configurations per preset


def generate(preset, out):
    """Run the command line for config/<preset>.yaml into `out`; (urdf text, controllers doc)."""
    assert ros2_control.main(['--config', str(REPO / 'config' / f'{preset}.yaml'),
                              '--out', str(out)]) == 0
    config = load_config(REPO / 'config' / f'{preset}.yaml')
    name = robot_chain(config.robot).name
    text = (out / f'{name}.ros2_control.urdf').read_text(encoding='utf-8')
    document = yaml.safe_load((out / 'controllers.yaml').read_text(encoding='utf-8'))
    return config, text, document


@pytest.fixture(scope='module', params=PRESETS)
def generated(request, tmp_path_factory):
    """(config, generated URDF text, controllers document) of one preset."""
    return generate(request.param, tmp_path_factory.mktemp(request.param))


def test_the_presets_pass_every_rule(generated):
    """Every parser, resource-manager and controller rule holds for the generated pair."""
    _, text, document = generated
    assert rules.urdf_violations(text) == []
    assert rules.controllers_violations(document, text) == []


def test_the_broadcaster_publishes_every_joint_and_rotor(generated):
    """JSB (its defaults) publishes each arm joint and its rotor with position and velocity."""
    config, text, document = generated
    joints = robot_chain(config.robot).joints
    kinds = rules.controllers(document)
    assert kinds[ros2_control.BROADCASTER][0] == rules.JSB
    params = kinds[ros2_control.BROADCASTER][1]
    published = dict(rules.joint_states(text, params))
    assert set(published) == {*joints, *rotor_names(joints)}
    assert all(fields['position'] and fields['velocity'] for fields in published.values())
    assert rules.state_topic(params) == STATE_TOPIC


def test_the_effort_controller_takes_fjr_commands_in_chain_order(generated):
    """effort_controller: JGEC over the chain's joints, on fjr's command topic, at rate_hz."""
    config, _, document = generated
    kind, params = rules.controllers(document)[ros2_control.EFFORT_CONTROLLER]
    assert kind == rules.JGEC
    assert params['joints'] == list(robot_chain(config.robot).joints)
    assert rules.command_topic(ros2_control.EFFORT_CONTROLLER) == COMMAND_TOPIC
    rate = document['controller_manager']['ros__parameters']['update_rate']
    assert type(rate) is int and rate == config.controller.rate_hz == 1000.0


def test_the_parsers_read_the_rotor_joints_as_written(generated):
    """urdfdom_py: each rotor is continuous, on its joint's parent, origin and axis, massless."""
    config, text, _ = generated
    chain = robot_chain(config.robot)
    robot = URDF.from_xml_string(text.encode())
    original = URDF.from_xml_string(chain.text.encode())
    assert len(robot.joints) == len(original.joints) + chain.n
    assert len(robot.links) == len(original.links) + chain.n
    for name, rotor in zip(chain.joints, rotor_names(chain.joints)):
        arm, motor = robot.joint_map[name], robot.joint_map[rotor]
        assert motor.type == 'continuous' and motor.parent == arm.parent
        assert motor.origin.xyz == arm.origin.xyz and motor.origin.rpy == arm.origin.rpy
        assert motor.axis == arm.axis
        assert robot.link_map[motor.child].inertial is None
        assert not any(j.parent == motor.child for j in robot.joints)  # a leaf


def configuration(model, angles):
    """Pinocchio configuration with the joints of `angles` {name: rad} set, others neutral."""
    q = pin.neutral(model)
    for name, angle in angles.items():
        joint = model.joints[model.getJointId(name)]
        if joint.nq == 1:
            q[joint.idx_q] = angle
        else:  # continuous: (cos, sin)
            q[joint.idx_q:joint.idx_q + 2] = math.cos(angle), math.sin(angle)
    return q


def test_the_arm_dynamics_are_the_originals(generated):
    """M(q), g(q) of the arm's joints from the generated URDF equal the original's to 1e-12.

    At seeded random angles of every joint and rotor; the rotor rows of M and g are zero.
    """
    config, text, _ = generated
    joints = robot_chain(config.robot).joints
    models = [pin.buildModelFromXML(t) for t in (robot_chain(config.robot).text, text)]
    for model in models:
        model.gravity.linear = np.array(config.robot.gravity)
    datas = [m.createData() for m in models]
    rng = np.random.default_rng(SEED)
    for _ in range(STATES):
        q = dict(zip(joints, rng.uniform(-math.pi, math.pi, len(joints))))
        rotors = dict(zip(rotor_names(joints), rng.uniform(-math.pi, math.pi, len(joints))))
        results = []
        for model, data, angles in zip(models, datas, (q, {**q, **rotors})):
            x = configuration(model, angles)
            M = pin.crba(model, data, x)
            M = np.triu(M) + np.triu(M, 1).T
            g = pin.computeGeneralizedGravity(model, data, x).copy()
            v = [model.joints[model.getJointId(n)].idx_v for n in joints]
            r = [model.joints[model.getJointId(n)].idx_v
                 for n in rotors if model.existJointName(n)]
            results.append((M[np.ix_(v, v)], g[v], M[r], g[r]))
        (M0, g0, _, _), (M1, g1, M_rotor, g_rotor) = results
        assert_allclose(M1, M0, rtol=0, atol=1e-12)
        assert_allclose(g1, g0, rtol=0, atol=1e-12)
        assert M_rotor.shape == (len(joints), len(joints) * 2) and not M_rotor.any()
        assert not g_rotor.any()


def test_the_original_is_kept_and_fjr_reads_only_the_original(generated):
    """The generated text is the original's up to </robot>, plus the additions.

    fjr_sim.urdf accepts the original and refuses the generated one (a link branching into two
    revolute joints).
    """
    config, text, _ = generated
    chain = robot_chain(config.robot)
    head = chain.text[:chain.text.rfind('</robot>')].rstrip()
    assert text.startswith(head) and text.endswith('</robot>\n')
    assert chain_from_text(chain.text, config.robot.tip_frame) == chain
    with pytest.raises(UrdfError, match='branches into joints'):
        chain_from_text(text, config.robot.tip_frame)


def initial_values(text):
    """{joint: {interface: initial value}} of the <ros2_control> block."""
    blocks = rules.hardware(ET.fromstring(text))
    return {p['name']: {i['name']: float(i['initial_value']) for i in p['state']}
            for b in blocks for p in b['components']}


def test_the_mock_starts_at_the_path_start(tmp_path):
    """Initial values: q_d(0) for each joint and its rotor, at rest.

    References: planar3_vertical's path.q constant terms; for paper.yaml the analytic inverse
    kinematics of the tip (1.05, 1.05) m with l1 = l2 = 1 m, elbow positive (to 1e-15 rad).
    """
    _, text, _ = generate('planar3_vertical', tmp_path / 'p3')
    values = initial_values(text)
    for joint, start in (('joint1', -1.2), ('joint2', 0.8), ('joint3', 0.5)):
        for name in (joint, f'{joint}_rotor'):
            assert values[name] == {'position': start, 'velocity': 0.0}
    _, text, _ = generate('paper', tmp_path / 'paper')
    q2 = math.acos((1.05 ** 2 + 1.05 ** 2 - 2.0) / 2.0)
    q1 = math.atan2(1.05, 1.05) - math.atan2(math.sin(q2), 1.0 + math.cos(q2))
    values = initial_values(text)
    for joint, start in (('joint1', q1), ('joint2', q2)):
        for name in (joint, f'{joint}_rotor'):
            assert values[name]['position'] == pytest.approx(start, abs=1e-15)
            assert values[name]['velocity'] == 0.0


def break_urdf(text, case):
    """The generated planar3 URDF with one deliberate fault (what each case names)."""
    if case == 'rotor joint fixed':
        return text.replace('<joint name="joint1_rotor" type="continuous">',
                            '<joint name="joint1_rotor" type="fixed">')
    if case == 'joint missing from the URDF':
        return text.replace('    <joint name="joint2_rotor">', '    <joint name="joint2_motor">')
    if case == 'missing plugin':
        return text.replace('<plugin>mock_components/GenericSystem</plugin>', '')
    if case == 'unknown plugin':
        return text.replace('mock_components/GenericSystem', 'mock_components/Generic')
    if case == 'bad initial value':
        return text.replace('<param name="initial_value">0.8</param>',
                            '<param name="initial_value">zero</param>', 1)
    if case == 'robot without a name':
        return text.replace('<robot name="fjr_planar3">', '<robot>')
    raise ValueError(case)


BROKEN = {'rotor joint fixed': "H8 component_parser.cpp parse_control_resources_from_urdf: "
                               "Joint 'joint1_rotor' is of type 'fixed'",
          'joint missing from the URDF': "Joint 'joint2_motor' not found in URDF",
          'missing plugin': 'H5 component_parser.cpp parse_resource_from_xml: Missing <plugin>',
          'unknown plugin': "H5 resource_manager.cpp load_hardware: plugin 'mock_components/"
                            "Generic'",
          'bad initial value': "H9 handle.hpp Handle: Invalid initial value : 'zero'",
          'robot without a name': 'M1 model.cpp parseURDF: No name given for the robot.'}


@pytest.mark.parametrize('case', BROKEN)
def test_the_checker_fails_a_broken_urdf(tmp_path, case):
    """Each deliberate fault is reported by the rule it breaks (so the checker can fail)."""
    _, text, _ = generate('planar3_vertical', tmp_path)
    broken = break_urdf(text, case)
    assert broken != text
    found = rules.urdf_violations(broken)
    assert any(v.startswith(BROKEN[case]) or BROKEN[case] in v for v in found), found


def test_a_fixed_rotor_joint_is_not_published(tmp_path):
    """JSB's URDF filter drops a rotor joint made fixed: fjr's controller would lack it."""
    _, text, document = generate('planar3_vertical', tmp_path)
    params = rules.controllers(document)[ros2_control.BROADCASTER][1]
    names = [n for n, _ in rules.joint_states(break_urdf(text, 'rotor joint fixed'), params)]
    assert 'joint1_rotor' not in names and 'joint2_rotor' in names


def test_urdfdom_refuses_a_robot_without_a_name(tmp_path, capfd):
    """Why a nameless robot is refused: urdfdom itself (in Pinocchio) does not load it."""
    _, text, _ = generate('planar3_vertical', tmp_path)
    pin.buildModelFromXML(text)
    capfd.readouterr()
    with pytest.raises(ValueError, match='does not contain a valid URDF model'):
        pin.buildModelFromXML(break_urdf(text, 'robot without a name'))
    assert 'No name given for the robot.' in capfd.readouterr().err


BROKEN_CONTROLLERS = {
    'rate not an int': (lambda d: d['controller_manager']['ros__parameters'].update(
        update_rate=1000.0), 'C1 controller_manager_parameters.yaml: update_rate 1000.0'),
    'unknown type': (lambda d: d['controller_manager']['ros__parameters'][
        'effort_controller'].update(type='effort_controllers/JointEffortController'),
        "C2 controller_manager.cpp load_controller: type 'effort_controllers/"),
    'forward controller without interface_name': (
        lambda d: d['controller_manager']['ros__parameters']['effort_controller'].update(
            type=rules.FCC), "F1 read_parameters: 'effort_controller': 'interface_name'"),
    'a rotor commanded': (lambda d: d['effort_controller']['ros__parameters']['joints'].append(
        'joint1_rotor'), 'F2 on_activate: '),
    'joints not a list': (lambda d: d['effort_controller']['ros__parameters'].update(
        joints='joint1'), "C3 *_parameters.yaml: 'effort_controller' parameter 'joints'"),
    'misspelt parameter': (lambda d: d['joint_state_broadcaster']['ros__parameters'].update(
        use_urdf_filter=True), "C3 fjr: 'joint_state_broadcaster' parameter 'use_urdf_filter'"),
}


@pytest.mark.parametrize('case', BROKEN_CONTROLLERS)
def test_the_checker_fails_a_broken_controllers_file(tmp_path, case):
    """Each deliberate fault in controllers.yaml is reported by the rule it breaks."""
    _, text, document = generate('planar3_vertical', tmp_path)
    change, message = BROKEN_CONTROLLERS[case]
    change(document)
    found = rules.controllers_violations(document, text)
    assert any(v.startswith(message) for v in found), found


def test_a_rerun_writes_the_same_bytes(tmp_path):
    """Deterministic: the same config gives byte-identical files (nothing of the machine)."""
    generate('puma560', tmp_path / 'a')
    generate('puma560', tmp_path / 'b')
    for name in ('puma560.ros2_control.urdf', 'controllers.yaml'):
        assert (tmp_path / 'a' / name).read_bytes() == (tmp_path / 'b' / name).read_bytes()
    assert sorted(p.name for p in (tmp_path / 'a').iterdir()) == [
        'controllers.yaml', 'puma560.ros2_control.urdf']  # no probe or partial file left


def write_config(folder, preset='planar3_vertical', urdf=None, **controller):
    """A copy of config/<preset>.yaml in `folder`, with `controller` keys changed.

    Its robot.urdf is the preset's as an absolute path, or `urdf`.
    """
    source = REPO / 'config' / f'{preset}.yaml'
    document = yaml.safe_load(source.read_text())
    params = document['/**']['ros__parameters']
    params['robot']['urdf'] = str(urdf or (REPO / 'config' / params['robot']['urdf']))
    params['controller'].update(controller)
    path = folder / f'{preset}_changed.yaml'
    path.write_text(yaml.safe_dump(document))
    return path


def unwritable_folder(tmp_path):
    """A folder this process cannot create files in (root: sysfs, which refuses files)."""
    if os.geteuid() == 0:
        return Path('/sys')
    folder = tmp_path / 'read_only'
    folder.mkdir()
    folder.chmod(0o555)
    return folder


def refusal(tmp_path, case):
    """(config path, out folder, expected message) of one bad input."""
    out = tmp_path / 'out'
    p3 = REPO / 'config' / 'planar3_vertical.urdf'
    if case == 'rate not a whole number of Hz':
        return (write_config(tmp_path, rate_hz=2.5), out,
                'controller.rate_hz = 2.5 Hz is not a whole number of Hz')
    if case == 'robot without a name':
        urdf = tmp_path / 'nameless.urdf'
        urdf.write_text(p3.read_text().replace('<robot name="fjr_planar3">', '<robot>'))
        return write_config(tmp_path, urdf=urdf), out, 'the robot has no name'
    if case == 'robot name not a file name':
        urdf = tmp_path / 'slash.urdf'
        urdf.write_text(p3.read_text().replace('"fjr_planar3"', '"../arm"'))
        return (write_config(tmp_path, urdf=urdf), out,
                "the robot name '../arm' is not usable as a file name")
    if case == 'rotor name taken':
        urdf = tmp_path / 'taken.urdf'
        urdf.write_text(p3.read_text().replace('"link3"', '"joint2_rotor_link"'))
        return (write_config(tmp_path, urdf=urdf), out,
                "the URDF already has a joint or link named 'joint2_rotor_link'")
    if case == 'a generated URDF as robot.urdf':
        generate('planar3_vertical', tmp_path / 'first')
        urdf = tmp_path / 'first' / 'fjr_planar3.ros2_control.urdf'
        return (write_config(tmp_path, urdf=urdf), out,
                f'robot.urdf {urdf} already has a <ros2_control> block')
    config = REPO / 'config' / 'planar3_vertical.yaml'
    if case == 'out is a file':
        out.write_text('')
        return config, out, f'--out {out}: it is a file, not a folder'
    if case == 'out parent missing':
        return config, tmp_path / 'missing' / 'out', 'its parent folder'
    if case == 'out not writable':
        folder = unwritable_folder(tmp_path)
        return config, folder, f'--out {folder}: the folder is not writable'
    raise ValueError(case)


REFUSALS = ('rate not a whole number of Hz', 'robot without a name', 'robot name not a file name',
            'rotor name taken', 'a generated URDF as robot.urdf', 'out is a file',
            'out parent missing', 'out not writable')


def snapshot(path):
    """What is at `path`: a folder's listing, a file's bytes, or None."""
    if path.is_dir():
        return sorted(path.iterdir())
    return path.read_bytes() if path.exists() else None


@pytest.mark.parametrize('case', REFUSALS)
def test_bad_input_exits_2_before_writing(tmp_path, capsys, case):
    """Exit code 2, a message naming the problem, and nothing written at --out."""
    config, out, message = refusal(tmp_path, case)
    before = snapshot(out)
    assert ros2_control.main(['--config', str(config), '--out', str(out)]) == 2
    assert message in capsys.readouterr().err
    assert snapshot(out) == before


def test_fjr_refuses_a_generated_urdf_as_its_robot(tmp_path):
    """Pointing robot.urdf at the generated file: fjr's tools refuse it (fjr_sim.urdf)."""
    generate('planar3_vertical', tmp_path / 'first')
    config = load_config(write_config(
        tmp_path, urdf=tmp_path / 'first' / 'fjr_planar3.ros2_control.urdf'))
    with pytest.raises(ConfigError, match=r'robot\.urdf: .*branches into joints'):
        robot_chain(config.robot)


def test_the_command_line_from_the_repository_root(tmp_path):
    """`python -m fjr_sim.ros2_control --config config/puma560.yaml --out DIR`: both files."""
    result = subprocess.run(
        [sys.executable, '-m', 'fjr_sim.ros2_control', '--config', 'config/puma560.yaml',
         '--out', str(tmp_path)], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == [str(tmp_path / 'puma560.ros2_control.urdf'),
                                     str(tmp_path / 'controllers.yaml')]
