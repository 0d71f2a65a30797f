"""fjr_sim.poses, the frames of /tf (live and recorded): every frame's full pose, the tip's too.

Reference: Pinocchio 4.1's frame placements (framesForwardKinematics, data.oMf) of the same URDF,
an independent rigid-body library, to 1e-12 at seeded random link angles; the quaternions by
SciPy's Rotation (to 1e-12); the recordings' CDR bytes decoded by rosbags (to the last bit).
The tip URDF is the vertical 3-joint preset whose fixed tip joint turns its frame
(`<origin rpy="0 0.3 0"/>`, child `gripper`): issue 16's case of a tip frame that /tf gave the
forearm's orientation.
"""

import math

import numpy as np
import pinocchio as pin
import pytest
from reference.presets import CONFIG
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from fjr_dlcc import tf
from fjr_ros.cdr import TF_MESSAGE
from fjr_sim import poses
from fjr_sim.urdf import chain_from_text

TIP_PITCH = 0.3  # rotation of the gripper frame about the forearm's y axis [rad]
TIP_JOINT = ('<child link="tip"/>\n    <origin xyz="0.3 0.0 0.0" rpy="0.0 0.0 0.0"/>',
             f'<child link="gripper"/>\n    <origin xyz="0.3 0.0 0.0" rpy="0 {TIP_PITCH} 0"/>')


def gripper_urdf():
    """config/planar3_vertical.urdf with its tip frame `gripper` turned by TIP_PITCH about y."""
    text = (CONFIG / 'planar3_vertical.urdf').read_text(encoding='utf-8')
    assert TIP_JOINT[0] in text
    return text.replace(TIP_JOINT[0], TIP_JOINT[1]).replace('<link name="tip">',
                                                            '<link name="gripper">')


CASES = {
    'gripper': (gripper_urdf, 'gripper'),
    'paper_arm': (lambda: (CONFIG / 'paper_arm.urdf').read_text(encoding='utf-8'), 'tip'),
    'puma560': (lambda: (CONFIG / 'puma560.urdf').read_text(encoding='utf-8'), 'tool0'),
}


@pytest.fixture(params=sorted(CASES))
def case(request):
    """(URDF text, validated chain) of each case."""
    make, tip = CASES[request.param]
    text = make()
    return text, chain_from_text(text, tip)


def pinocchio_poses(text, names, q):
    """Pinocchio's placement (4 × 4) of each frame `names` in the base at link angles q [rad]."""
    model = pin.buildModelFromXML(text)
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, float))
    return np.array([data.oMf[model.getFrameId(name, pin.BODY)].homogeneous for name in names])


def test_frames_are_the_actuated_links_then_the_tip(case):
    _, chain = case
    base, names = poses.frames(chain)
    assert base == chain.base_link
    assert names == (*chain.links, chain.tip_frame)


def test_every_frame_pose_equals_pinocchios_frame_placement(case):
    """All frames, rotation included, at 20 seeded random link angles: to 1e-12."""
    text, chain = case
    names = poses.frames(chain)[1]
    qs = np.random.default_rng(16).uniform(-math.pi, math.pi, size=(20, chain.n))
    got = poses.link_poses(chain, qs)
    assert got.shape == (20, len(names), 4, 4)
    for q, frame_poses in zip(qs, got):
        np.testing.assert_allclose(frame_poses, pinocchio_poses(text, names, q), rtol=0,
                                   atol=1e-12)


def test_the_tip_frame_keeps_the_rotation_of_its_fixed_joint():
    """The gripper is the forearm turned by TIP_PITCH about its y axis, not the forearm's pose."""
    chain = chain_from_text(gripper_urdf(), 'gripper')
    q = np.random.default_rng(7).uniform(-math.pi, math.pi, size=(5, chain.n))
    for frame_poses in poses.link_poses(chain, q):
        forearm, gripper = frame_poses[-2], frame_poses[-1]
        turn = Rotation.from_euler('y', TIP_PITCH).as_matrix()
        np.testing.assert_allclose(gripper[:3, :3], forearm[:3, :3] @ turn, rtol=0, atol=1e-12)
        assert np.abs(gripper[:3, :3] - forearm[:3, :3]).max() > 0.1


def test_no_link_angles_give_no_poses(case):
    _, chain = case
    assert poses.link_poses(chain, np.zeros((0, chain.n))).shape == (0, chain.n + 1, 4, 4)


@pytest.mark.parametrize('seed', range(4))
def test_quaternion_is_scipys_on_every_branch(seed):
    """Random rotations, and half turns about x, y, z (trace −1: Shepperd's other branches)."""
    rng = np.random.default_rng(seed)
    rotations = [*Rotation.random(50, random_state=rng).as_matrix(),
                 *(Rotation.from_rotvec(axis * (math.pi - 1e-3 * seed)).as_matrix()
                   for axis in np.eye(3))]
    for R in rotations:
        x, y, z, w = poses.quaternion(R)
        assert math.isclose(x * x + y * y + z * z + w * w, 1.0, abs_tol=1e-12)
        np.testing.assert_allclose(Rotation.from_quat((x, y, z, w)).as_matrix(), R, rtol=0,
                                   atol=1e-12)


def test_recorded_tf_message_holds_the_poses(case):
    """fjr_dlcc.tf's CDR bytes, decoded by rosbags: each frame's translation and quaternion."""
    _, chain = case
    base, names = poses.frames(chain)
    q = np.random.default_rng(3).uniform(-1.0, 1.0, size=(1, chain.n))
    frame_poses = poses.link_poses(chain, q)[0]
    message = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(
        tf.encode_tf(1_234_000_000, base, names, frame_poses), TF_MESSAGE)
    assert [t.child_frame_id for t in message.transforms] == list(names)
    expected = poses.transforms(names, frame_poses)
    for t, (name, xyz, quaternion) in zip(message.transforms, expected):
        assert t.child_frame_id == name
        assert t.header.frame_id == base
        assert (t.header.stamp.sec, t.header.stamp.nanosec) == (1, 234_000_000)
        p, r = t.transform.translation, t.transform.rotation
        assert (p.x, p.y, p.z) == xyz and (r.x, r.y, r.z, r.w) == quaternion


def test_the_recorders_frames_follow_the_config_robot(paper_config):
    """fjr_dlcc.tf keeps its config-robot interface (fjr_dlcc.trial_bag): fjr_sim.poses' frames."""
    from fjr_sim import robot as robots

    chain = robots.robot_chain(paper_config.robot)
    qs = [[0.1, 0.2], [-0.3, 1.0]]
    assert tf.frames(paper_config.robot) == poses.frames(chain) == ('base_link',
                                                                    ('link1', 'link2', 'tip'))
    assert np.array_equal(tf.link_poses(paper_config.robot, qs), poses.link_poses(chain, qs))
