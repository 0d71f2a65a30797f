"""The payload as a body (robot.payload_com, robot.payload_gyration) against independent models.

References: Pinocchio (test/reference/pinocchio_arm.py: pin.Inertia of the body, placed by the
tip frame's SE3) for M, g and s at seeded states, |a − b| ≤ 1e-12·(1 + |b|), on every preset
and on a URDF whose tip frame is turned; the sympy Lagrangian of the planar chain with the body
(test/reference/sympy_planar.py) for s, ṡ, s̈ (1e-12) and for a link_fl trial's torques replayed
by numpy RK4 (1e-9 rad, rad/s, as test_any_arm's replay without a body); the parameter vector
against its own definition, exactly (p(m) = p(0) + m·(p(1) − p(0)) bit for bit); a recording's
payload markers against the config and its /tf tip frame against Pinocchio's frame pose.
"""

from contextlib import nullcontext
from dataclasses import replace
import math
import xml.etree.ElementTree as ET

from conftest import REPO
import numpy as np
import pinocchio as pin
import pytest
from reference.pinocchio_arm import PinocchioArm
from reference.presets import make_urdfs
from reference.sympy_planar import PlanarLinks, planar_model, replay
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from fjr_controller.trial import evaluate_samples, setup_trial, simulate_fast
from fjr_dlcc.study import method_config
from fjr_dlcc.trial_bag import Recorded, write_trial
from fjr_ros.cdr import OK, DiagnosticStatus, encode_clock, encode_joint_state
from fjr_sim import robot as robots
from fjr_sim.arm import param_layout
from fjr_sim.markers import PAYLOAD_COM, PAYLOAD_GYRATION, payload_markers
from fjr_sim.params import ConfigError, PlantError, config_from_dict, load_config
from fjr_sim.payload import unit_body
from fjr_sim.state import joint_state_names
from fjr_sim.topics import PAYLOAD_MARKERS_TOPIC, TF_TOPIC

PRESETS = ('paper_urdf.yaml', 'planar3_vertical.yaml', 'puma560.yaml')
COM = (0.12, -0.05, 0.08)  # [m] in the tip frame
RADII = (0.03, 0.05, 0.07)  # [m] about the centre of mass, along the tip frame's axes
TOL = 1e-12


def close(a, b, tol=TOL):
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape
    assert np.all(np.abs(a - b) <= tol * (1.0 + np.abs(b))), np.max(np.abs(a - b))


def with_body(config, com=COM, radii=RADII):
    return replace(config, robot=replace(config.robot, payload_com=com, payload_gyration=radii))


def preset(name):
    return with_body(load_config(REPO / 'config' / name))


@pytest.mark.parametrize('name', PRESETS)
def test_the_parameter_vector_is_affine_in_the_payload(name):
    """p(m) == p(0) + m·(p(1) − p(0)) exactly (model, true plant); the body part is m·[1, c, J]."""
    robot = preset(name).robot
    n = robots.joint_count(robot)
    error = PlantError(K=0.1, Jr=-0.2, mass=0.05, com=-0.03, inertia=0.2)
    for plant_error in (None, error):
        p0, p1 = (robots.parameters(robot, m, plant_error) for m in (0.0, 1.0))
        for m in (0.3, 1.7, 4.25, 12.5):
            assert np.array_equal(robots.parameters(robot, m, plant_error), p0 + m * (p1 - p0))
    c = np.array(COM)
    J = np.diag(np.square(RADII)) + (c @ c) * np.eye(3) - np.outer(c, c)
    body = robots.parameters(robot, 2.0)[param_layout(n)['payload']]
    close(body, 2.0 * np.array([1.0, *COM, J[0, 0], J[1, 1], J[2, 2], J[0, 1], J[0, 2], J[1, 2]]),
          1e-15)


def test_the_end_effector_mass_stays_out_of_the_payload(paper_config):
    """The planar arm's m_ee is its own slot: p stays affine in the payload with m_ee > 0."""
    robot = replace(paper_config.robot, m_ee=0.1, payload_com=(0.1, 0.0, 0.0))
    p0, p1 = robots.parameters(robot, 0.0), robots.parameters(robot, 1.0)
    assert p0[param_layout(2)['m_ee']].tolist() == [0.1]
    assert np.array_equal(robots.parameters(robot, 0.7), p0 + 0.7 * (p1 - p0))
    assert np.array_equal(p1[param_layout(2)['payload']], unit_body(robot))


def turned_tip(tmp_path):
    """config/planar3_vertical.urdf with its tip frame turned (rpy 0.3, −0.5, 1.1) and moved."""
    root = ET.parse(REPO / 'config' / 'planar3_vertical.urdf').getroot()
    joint = next(j for j in root.iter('joint') if j.get('name') == 'tip_joint')
    joint.find('origin').set('rpy', '0.3 -0.5 1.1')
    joint.find('origin').set('xyz', '0.3 0.02 -0.04')
    path = tmp_path / 'turned.urdf'
    path.write_text(ET.tostring(root, encoding='unicode'))
    return path


@pytest.mark.parametrize('name', [*PRESETS, 'turned tip frame'])
def test_the_body_against_pinocchio(name, tmp_path):
    """M, g and s with the body of 0.7 kg at 60 seeded states, against Pinocchio's."""
    if name == 'turned tip frame':
        config = preset('planar3_vertical.yaml')
        config = replace(config, robot=replace(config.robot, urdf=str(turned_tip(tmp_path))))
    else:
        config = preset(name)
    robot = config.robot
    chain = robots.robot_chain(robot)
    arm, p = robots.numeric(robot), robots.parameters(robot, 0.7)
    ref = PinocchioArm(robot.urdf, chain.joints, chain.tip_frame, robot.gravity, 0.7, RADII, COM)
    rng = np.random.default_rng(17)
    for _ in range(60):
        q, dq, ddq = rng.uniform(-2.0, 2.0, (3, chain.n))
        close(arm.mass_matrix(q, p), ref.mass_matrix(q))
        close(arm.gravity(q, p), ref.gravity(q))
        close(arm.inverse_dynamics(q, dq, ddq, p), ref.inverse_dynamics(q, dq, ddq))
        close(arm.tip(q), ref.tip(q))


@pytest.fixture(scope='module')
def planar3_sympy():
    table = make_urdfs().PLANAR3
    lengths, masses = table['lengths'], table['masses']
    return planar_model(PlanarLinks(
        tuple(lengths), tuple(masses), tuple(length / 2.0 for length in lengths),
        tuple(m * length ** 2 / 12.0 for m, length in zip(masses, lengths)), 9.81))


def test_the_body_against_a_sympy_lagrangian(planar3_sympy):
    """S, ṡ, s̈ of the vertical 3-joint arm with the body (in the plane: c_x, c_y and r_z)."""
    robot = preset('planar3_vertical.yaml').robot
    arm, p = robots.numeric(robot), robots.parameters(robot, 0.7)
    rng = np.random.default_rng(23)
    for _ in range(60):
        q, dq, ddq, d3q, d4q = rng.uniform(-2.0, 2.0, (5, 3))
        for mine, theirs in zip(arm.inverse_dynamics_jet(q, dq, ddq, d3q, d4q, p),
                                planar3_sympy.jet(q, dq, ddq, d3q, d4q, 0.7, RADII[2], COM[:2])):
            close(mine, theirs)


def test_an_offset_body_replayed_from_torques_against_sympy(planar3_sympy):
    """A link_fl trial with 0.4 kg 12 cm out: its applied torques replayed on the Lagrangian.

    The law's model carries the same body (model_knows_payload); the trial's states against
    numpy RK4 on the sympy model with the torques held over each period: 1e-9 rad, rad/s (an
    open loop over 5000 steps lets rounding grow).
    """
    config = method_config(preset('planar3_vertical.yaml'), 'link_fl')
    setup = setup_trial(config, 0.4)
    states, commands, reason, _ = simulate_fast(setup)
    assert not reason
    trial = evaluate_samples(setup, states, commands)
    assert np.max(trial.tip_error) < 0.5e-6  # the body is in the law's model too
    robot = config.robot
    replayed = replay(planar3_sympy, states[0], trial.tau[:-1], setup.period_ns / 1e9, robot.K,
                      robot.Jr, 0.4, RADII[2], com=COM[:2])
    assert np.max(np.abs(replayed - states)) < 1e-9
    centred = setup_trial(method_config(load_config(REPO / 'config' / 'planar3_vertical.yaml'),
                                        'link_fl'), 0.4)
    assert np.max(np.abs(np.array(centred.x0) - np.array(setup.x0))) > 1e-3  # the body counts


@pytest.mark.parametrize(('changes', 'message'), [
    ({'payload_com': (math.nan, 0.0, 0.0)}, r'robot\.payload_com\[0\] must be finite'),
    ({'payload_com': (0.0, 0.0, math.inf)}, r'robot\.payload_com\[2\] must be finite'),
    ({'payload_com': (0.1, 0.0)}, r'robot\.payload_com needs at least 3 value'),
    ({'payload_com': (0.1, 0.0, 0.0, 0.0)}, r'robot\.payload_com needs 3 values'),
    ({'payload_gyration': -0.01}, r'robot\.payload_gyration = -0\.01 is outside .*\[0, inf\]'),
    ({'payload_gyration': (0.1, -0.02, 0.1)}, r'robot\.payload_gyration\[1\] = -0\.02 is outside'),
    ({'payload_gyration': (0.1, 0.1)}, r'robot\.payload_gyration has 2 values; give one radius'),
    ({'payload_gyration': (0.1, math.nan, 0.1)}, r'robot\.payload_gyration\[1\] must be finite'),
])
def test_a_bad_body_is_refused_naming_the_key(paper_config, changes, message):
    """Non-finite or out-of-range values and wrong lengths, refused as the config is read."""
    data = paper_config.to_dict()
    data['robot'].update({k: list(v) if isinstance(v, tuple) else v for k, v in changes.items()})
    with pytest.raises(ConfigError, match=message):
        config_from_dict(data)


def test_the_payload_markers_are_the_body(paper_config):
    """Centre of mass, and the ellipsoid of gyration (diameters 2·r) only with every r > 0."""
    robot = preset('planar3_vertical.yaml').robot
    (com, com_at), (ellipsoid, at) = payload_markers(robot)
    assert com == PAYLOAD_COM and com_at == at == COM
    assert ellipsoid.ns == PAYLOAD_GYRATION.ns and ellipsoid.id == PAYLOAD_GYRATION.id
    assert ellipsoid.scale == tuple(2.0 * r for r in RADII)
    assert payload_markers(paper_config.robot) == [(PAYLOAD_COM, (0.0, 0.0, 0.0))]


def test_a_recording_holds_the_payload_in_the_tip_frame(tmp_path):
    """The bag's payload markers are the body in tip_frame; /tf turns that frame as the URDF does.

    Reference: Pinocchio's pose of the (turned) tip frame at the recorded link angles (1e-12),
    the config's payload_com and 2·payload_gyration for the markers (exact).
    """
    config = preset('planar3_vertical.yaml')
    config = replace(config, robot=replace(config.robot, urdf=str(turned_tip(tmp_path))),
                     path=replace(config.path, duration=0.02))
    setup = setup_trial(method_config(config, 'link_fl'), 0.3)
    states, commands, reason, measured = simulate_fast(setup)
    trial = evaluate_samples(setup, states, commands, reason, measured)
    period, n = setup.period_ns, setup.chain.n
    names = joint_state_names(setup.chain.joints)
    raw = [encode_joint_state(k * period, names, x[:2 * n], x[2 * n:], (0.0,) * (2 * n))
           for k, x in enumerate(states)]
    recorded = Recorded(setup, raw, [], [], [encode_clock(0)], [], trial)
    status = DiagnosticStatus(OK, 'fjr/dlcc: trial verdict', 'pass', 'fjr_dlcc')
    write_trial(tmp_path / 'bag', recorded, {'method': 'link_fl'}, {'outcome': 'pass'}, status,
                nullcontext)
    store = get_typestore(Stores.ROS2_JAZZY)
    got = {PAYLOAD_MARKERS_TOPIC: [], TF_TOPIC: []}
    with Reader(tmp_path / 'bag') as reader:
        wanted = [c for c in reader.connections if c.topic in got]
        for connection, log_ns, data in reader.messages(connections=wanted):
            got[connection.topic].append((log_ns, store.deserialize_cdr(data, connection.msgtype)))
    ((log_ns, array),) = got[PAYLOAD_MARKERS_TOPIC]
    com, ellipsoid = array.markers
    assert log_ns == 0 and {m.header.frame_id for m in array.markers} == {'tip'}
    for m in (com, ellipsoid):
        assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == COM
        assert m.pose.orientation.w == 1.0
    assert (ellipsoid.scale.x, ellipsoid.scale.y, ellipsoid.scale.z) == tuple(2 * r for r in RADII)
    ref = PinocchioArm(config.robot.urdf, setup.chain.joints, 'tip', config.robot.gravity)
    for log_ns, tf in got[TF_TOPIC][::5]:
        (tip,) = [t for t in tf.transforms if t.child_frame_id == 'tip']
        q = states[log_ns // period][:n]
        pin.framesForwardKinematics(ref.model, ref.data, q)
        pose = ref.data.oMf[ref.tip_id]
        r = tip.transform.rotation
        turned = pin.Quaternion(r.w, r.x, r.y, r.z).toRotationMatrix()
        close(turned, pose.rotation)
        t = tip.transform.translation
        close([t.x, t.y, t.z], pose.translation)
