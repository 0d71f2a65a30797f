"""fjr_sim.urdf: what it accepts, what it refuses (inline URDFs), and the three shipped presets.

Reference for the presets: the tables in config/make_urdfs.py (joints, tip link, tip offset) and
the files it writes, which must be byte-identical to the ones in config/. For URDF defaults left
out: the same URDF with them written, and Pinocchio.
"""

from dataclasses import replace
import math
import re

import numpy as np
import pytest
from reference.pinocchio_arm import PinocchioArm
from reference.presets import CONFIG, make_urdfs

from fjr_sim import robot as robots
from fjr_sim.params import load_config
from fjr_sim.urdf import Chain, UrdfError, chain_from_text, load_chain


def link(name, mass=1.0, inertia=(0.1, 0.1, 0.1, 0.0, 0.0, 0.0)):
    """A <link>; mass None: no <inertial> (a pure frame)."""
    if mass is None:
        return f'<link name="{name}"/>'
    ixx, iyy, izz, ixy, ixz, iyz = inertia
    return (f'<link name="{name}"><inertial><origin xyz="0.1 0 0"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}" ixy="{ixy}" ixz="{ixz}" iyz="{iyz}"/>'
            '</inertial></link>')


def joint(name, parent, child, kind='revolute', xyz='0 0 0', rpy='0 0 0', axis='0 0 1',
          extra=''):
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/>'
            f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
            f'<limit effort="1" velocity="1" lower="-1" upper="1"/>{extra}</joint>')


def robot(*parts):
    return '<?xml version="1.0"?><robot name="r">' + ''.join(parts) + '</robot>'


def two_link(*extra, j2='revolute', link2=None):
    """Arm base -> joint1 -> link1 -> joint2 -> link2 -> tip_joint (fixed) -> tip, plus `extra`."""
    return robot(link('base', None), link('link1'), link2 or link('link2'), link('tip', None),
                 joint('joint1', 'base', 'link1'), joint('joint2', 'link1', 'link2', j2, '1 0 0'),
                 joint('tip_joint', 'link2', 'tip', 'fixed', '1 0 0'), *extra)


def test_two_link_chain_is_read():
    chain = chain_from_text(two_link(), 'tip')
    assert isinstance(chain, Chain) and chain.name == 'r' and chain.n == 2
    assert chain.joints == ('joint1', 'joint2') and chain.links == ('link1', 'link2')
    assert chain.base_link == 'base' and chain.tip_link == 'link2'
    assert chain.tip_offset == (1.0, 0.0, 0.0)
    assert chain.axes == ((0.0, 0.0, 1.0), (0.0, 0.0, 1.0))


def test_tip_offset_composes_fixed_joints_with_rotation():
    """Reference: by hand, (1, 0, 0) then a quarter turn about z, then (0.2, 0, 0): (1, 0.2, 0)."""
    text = robot(link('base', None), link('link1'), link('flange', None), link('tool', None),
                 joint('joint1', 'base', 'link1'),
                 joint('f', 'link1', 'flange', 'fixed', '1 0 0', f'0 0 {math.pi / 2!r}'),
                 joint('t', 'flange', 'tool', 'fixed', '0.2 0 0'))
    chain = chain_from_text(text, 'tool')
    assert chain.tip_link == 'link1'
    assert chain.tip_offset == pytest.approx((1.0, 0.2, 0.0), abs=1e-15)
    assert chain_from_text(text, 'link1').tip_offset == (0.0, 0.0, 0.0)


def test_axes_are_normalized_and_continuous_joints_accepted():
    chain = chain_from_text(two_link(j2='continuous').replace('0 0 1', '0 0 2'), 'tip')
    assert chain.axes == ((0.0, 0.0, 1.0), (0.0, 0.0, 1.0))


def test_fixed_leaf_frames_may_branch_off():
    """A camera frame (with mass) on link 1 and a tool frame next to the tip: still a chain."""
    chain = chain_from_text(two_link(link('camera'), link('tool', None),
                                     joint('cam', 'link1', 'camera', 'fixed', '0.5 0 0'),
                                     joint('tool_joint', 'link2', 'tool', 'fixed')), 'tip')
    assert chain.joints == ('joint1', 'joint2')


@pytest.mark.parametrize('kind', ['prismatic', 'floating', 'planar'])
def test_refuses_a_joint_type_on_the_path(kind):
    with pytest.raises(UrdfError, match=f"<text>: joint 'joint2' is of type '{kind}'"):
        chain_from_text(two_link(j2=kind), 'tip')


def test_refuses_a_prismatic_joint_off_the_path():
    extra = (link('slider'), joint('slide', 'link1', 'slider', 'prismatic'))
    with pytest.raises(UrdfError, match="joint 'slide' is of type 'prismatic'"):
        chain_from_text(two_link(*extra), 'tip')


def test_refuses_a_branch_into_revolute_joints():
    extra = (link('finger'), joint('joint3', 'link1', 'finger'))
    with pytest.raises(UrdfError, match=r"link 'link1' branches into joints \['joint2', 'joint3'"):
        chain_from_text(two_link(*extra), 'tip')


def test_refuses_an_actuated_joint_beyond_the_tip():
    with pytest.raises(UrdfError, match="revolute joint 'joint2' is not between the base link"):
        chain_from_text(two_link(), 'link1')


def test_refuses_an_unknown_tip_frame_and_lists_the_links():
    with pytest.raises(UrdfError, match=r"tip_frame 'tool0' is not a link.*\['base', 'link1'"):
        chain_from_text(two_link(), 'tool0')


@pytest.mark.parametrize('mass', ['0.0', '-1.0', 'nan'])
def test_refuses_a_moving_link_without_mass(mass):
    with pytest.raises(UrdfError, match=r"link 'link2': mass = .* kg; a moving link needs"):
        chain_from_text(two_link(link2=link('link2', mass)), 'tip')


def test_refuses_an_inertia_that_is_not_positive_definite():
    """Eigenvalues of [[1, 2, 0], [2, 1, 0], [0, 0, 1]] are −1, 1, 3."""
    bad = link('link2', 1.0, (1.0, 1.0, 1.0, 2.0, 0.0, 0.0))
    with pytest.raises(UrdfError, match="link 'link2': inertia eigenvalues -1, 1, 3 kg"):
        chain_from_text(two_link(link2=bad), 'tip')


def test_refuses_a_massless_fixed_body_on_a_moving_link():
    extra = (link('camera', 0.0), joint('cam', 'link2', 'camera', 'fixed'))
    with pytest.raises(UrdfError, match=r"link 'camera': mass = 0\.0 kg"):
        chain_from_text(two_link(*extra), 'tip')


def test_refuses_an_actuated_child_without_inertial():
    message = "link 'link2', moved by joint 'joint2', has no <inertial>"
    with pytest.raises(UrdfError, match=message):
        chain_from_text(two_link(link2=link('link2', None)), 'tip')


def test_the_fixed_base_needs_no_inertia():
    text = two_link().replace('<link name="base"/>', link('base', 0.0))
    assert chain_from_text(text, 'tip').base_link == 'base'


def test_refuses_an_axis_of_zero_length():
    text = two_link().replace('<axis xyz="0 0 1"/><limit', '<axis xyz="0 0 0"/><limit', 1)
    with pytest.raises(UrdfError, match=r"joint 'joint1': axis \(0.0, 0.0, 0.0\) has zero len"):
        chain_from_text(text, 'tip')


def test_refuses_a_mimic_joint():
    parent = '<parent link="link1"/>'  # only joint2's
    text = two_link().replace(parent, parent + '<mimic joint="joint1"/>')
    with pytest.raises(UrdfError, match="joint 'joint2' is a mimic joint"):
        chain_from_text(text, 'tip')


def test_refuses_a_chain_without_actuated_joint():
    text = two_link().replace('type="revolute"', 'type="fixed"')
    with pytest.raises(UrdfError, match="no revolute or continuous joint between 'base' and"):
        chain_from_text(text, 'tip')


@pytest.mark.parametrize('text, message', [
    ('<robot name="r"><link', 'not well-formed XML'),
    ('<model/>', 'the root element is <model>'),
    (robot(link('a', None), link('b', None)), r"one root link .*found \['a', 'b'\]"),
    (robot(link('a', None), joint('j', 'a', 'nowhere')), "joint 'j': its child link 'nowhere'"),
    (robot(link('a', None), link('b'), link('c'), joint('j1', 'b', 'c'), joint('j2', 'c', 'b')),
     r"links \['b', 'c'\] are not connected"),
    (two_link().replace('xyz="1 0 0"', 'xyz="1 0"', 1), r'xyz="1 0" must be three finite'),
])
def test_refuses_malformed_descriptions(text, message):
    with pytest.raises(UrdfError, match=message):
        chain_from_text(text, 'a')


def test_load_chain_names_the_file(tmp_path):
    path = tmp_path / 'arm.urdf'
    path.write_text(two_link(j2='prismatic'))
    message = re.escape(f"{path}: joint 'joint2' is of type 'prismatic'")
    with pytest.raises(UrdfError, match=message):
        load_chain(path, 'tip')
    with pytest.raises(UrdfError, match=r'missing\.urdf: cannot read'):
        load_chain(tmp_path / 'missing.urdf', 'tip')


@pytest.mark.parametrize('name, tip, n, tip_link, offset', [
    ('paper_arm', 'tip', 2, 'link2', (1.0, 0.0, 0.0)),
    ('planar3_vertical', 'tip', 3, 'link3', (0.3, 0.0, 0.0)),
    ('puma560', 'tool0', 6, 'link6', (0.0, 0.0, 0.1)),
])
def test_presets_load(name, tip, n, tip_link, offset):
    chain = load_chain(CONFIG / f'{name}.urdf', tip)
    assert chain.joints == tuple(f'joint{i}' for i in range(1, n + 1))
    assert chain.links == tuple(f'link{i}' for i in range(1, n + 1))
    assert chain.base_link == 'base_link' and chain.tip_link == tip_link
    assert chain.tip_offset == offset and chain.axes == ((0.0, 0.0, 1.0),) * n
    assert chain.text == (CONFIG / f'{name}.urdf').read_text()


def test_generator_reproduces_the_presets_byte_for_byte():
    for name, make in make_urdfs().PRESETS.items():
        assert make().encode() == (CONFIG / name).read_bytes(), name


def test_refuses_joints_and_links_that_share_a_name():
    """Two <joint>s named joint2 (a tool frame given the revolute joint's name): named."""
    twice = two_link(link('tool', None), joint('joint2', 'link2', 'tool', 'fixed'))
    with pytest.raises(UrdfError, match=r"<text>: 1 name\(s\) given to more than one <joint>: "
                                        r"'joint2'; each <joint> needs its own name"):
        chain_from_text(twice, 'tip')
    with pytest.raises(UrdfError, match=r"more than one <link>: 'link1', 'tip'"):
        chain_from_text(two_link(link('tip', None), link('link1')), 'tip')


# planar3_vertical.urdf with a 0.3 kg tool hung below its tip frame by a fixed joint.
TOOL = ('<link name="tool"><inertial>{origin}<mass value="0.3"/><inertia ixx="0.001" ixy="0" '
        'ixz="0" iyy="0.002" iyz="0" izz="0.003"/></inertial></link>'
        '<joint name="tool_joint" type="fixed"><parent link="tip"/><child link="tool"/>'
        '{origin}</joint></robot>')
IDENTITY = '<origin xyz="0 0 0" rpy="0 0 0"/>'
JOINT1_ORIGIN = '<origin xyz="0.0 0.0 0.0" rpy="0.0 0.0 0.0"/>\n    <axis xyz="0 0 1"/>'
JOINT3_AXIS = ('<origin xyz="0.4 0.0 0.0" rpy="0.0 0.0 0.0"/>\n    <axis xyz="0 0 1"/>')


def test_urdf_defaults_left_out_are_the_identity_and_the_x_axis(tmp_path):
    """A fixed joint, a revolute joint and an <inertial> without <origin>, a joint without <axis>.

    adam 0.5 fails on each (AttributeError, TypeError); fjr writes URDF's defaults out (identity
    origin, axis 1 0 0). References: the same URDF with them written by hand, and Pinocchio
    (which reads the implicit file itself): M, g (gravity along −y) and the tool's position at
    20 seeded states, payload 0.7 kg, to 1e-12·(1 + |reference|).
    """
    config = load_config(CONFIG / 'planar3_vertical.yaml')
    base = (CONFIG / 'planar3_vertical.urdf').read_text()
    explicit = base.replace('</robot>', TOOL.format(origin=IDENTITY)).replace(
        JOINT3_AXIS, JOINT3_AXIS.replace('0 0 1', '1 0 0'))
    implicit = base.replace('</robot>', TOOL.format(origin='')).replace(
        JOINT1_ORIGIN, '<axis xyz="0 0 1"/>').replace(JOINT3_AXIS, JOINT3_AXIS.split('\n')[0])
    assert implicit.count('<origin') == explicit.count('<origin') - 3
    assert implicit.count('<axis') == explicit.count('<axis') - 1
    arms = {}
    for name, text in (('explicit', explicit), ('implicit', implicit)):
        path = tmp_path / f'{name}.urdf'
        path.write_text(text)
        robot = replace(config.robot, urdf=str(path), tip_frame='tool')
        arms[name] = robot, robots.numeric(robot)
    robot, implicit_arm = arms['implicit']
    explicit_arm = arms['explicit'][1]
    chain = robots.robot_chain(robot)
    p = robots.parameters(robot, 0.7)
    pinocchio = PinocchioArm(robot.urdf, chain.joints, 'tool', robot.gravity, 0.7, 0.0)
    rng = np.random.default_rng(21)
    for q in rng.uniform(-2.0, 2.0, (20, 3)):
        for mine, theirs in ((implicit_arm.mass_matrix(q, p), explicit_arm.mass_matrix(q, p)),
                             (implicit_arm.gravity(q, p), explicit_arm.gravity(q, p)),
                             (implicit_arm.tip(q), explicit_arm.tip(q)),
                             (implicit_arm.mass_matrix(q, p), pinocchio.mass_matrix(q)),
                             (implicit_arm.gravity(q, p), pinocchio.gravity(q)),
                             (implicit_arm.tip(q), pinocchio.tip(q))):
            mine, theirs = np.asarray(mine).reshape(-1), np.asarray(theirs).reshape(-1)
            assert np.all(np.abs(mine - theirs) <= 1e-12 * (1.0 + np.abs(theirs))), (mine, theirs)
