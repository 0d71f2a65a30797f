"""Write fjr's three URDF presets from the parameter tables below, whose sources are cited here.

    python config/make_urdfs.py      # rewrites paper_arm.urdf, planar3_vertical.urdf, puma560.urdf

Conventions: each link frame sits on its joint's axis; an inertia is about the link's centre of
mass, in the <inertial> frame; SI units (m, kg, kg·m²), radians. Joints are `revolute` (Pinocchio
maps `continuous` to two configuration variables); their <limit> is required by URDF but not
used by fjr. Each link has simple <visual> shapes for RViz and Foxglove (fjr_sim.visuals: a
joint housing, a rod to the next joint, a sphere at the tip), which fjr and Pinocchio ignore.
test/test_urdf.py checks that this script reproduces the files byte for byte.
"""

import math
from pathlib import Path
import sys

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # fjr_sim, when run as `python config/make_urdfs.py`

from fjr_sim import visuals  # noqa: E402

# fjr's config/paper.yaml arm: two uniform links, no gravity (the config carries K, Jr, motor).
PAPER = {
    'lengths': (1.0, 1.0),  # [m]
    'masses': (1.0, 1.0),  # [kg]
    'coms': (0.5, 0.5),  # joint to centre of mass [m]
    'izz': (1.0 / 12.0, 1.0 / 12.0),  # about the COM [kg·m²]
    'ixx': (1e-3, 1e-3),  # not in the paper: makes the inertia positive definite [kg·m²]
    'radius': 0.03,  # of the drawn rods (visuals only) [m]
}

# 3-joint arm in a vertical x–y plane, chosen for issue 11 (no published source).
PLANAR3 = {
    'lengths': (0.5, 0.4, 0.3),  # [m]
    'masses': (2.0, 1.5, 1.0),  # [kg]
    'radius': 0.03,  # rod radius for Ixx = m·r²/2 [m], also of the drawn rods
}

# Unimation PUMA 560, standard DH, from P. Corke, Robotics Toolbox for MATLAB,
# models/mdl_puma560.m ("params of 8/95"), which cites Corke & Armstrong-Hélouvry, "A search for
# consensus among model parameters reported for the PUMA 560 robot", ICRA 1994, pp. 1608-1613;
# its masses, centres of mass and inertias come from Armstrong, Khatib & Burdick, "The explicit
# dynamic model and inertial parameters of the PUMA 560 arm", ICRA 1986.
# Per link: d, a [m], alpha [rad], m [kg], r = COM in DH frame i [m], I = (Ixx, Iyy, Izz) about
# the COM in DH frame i [kg·m²] (products are 0 in the source), Jm motor inertia [kg·m²] and
# G gear ratio (rotor inertia reflected to the link side: Jm·G²).
PUMA560 = (
    dict(d=0.0, a=0.0, alpha=math.pi / 2, m=0.0, r=(0.0, 0.0, 0.0), I=(0.0, 0.35, 0.0),
         Jm=200e-6, G=-62.6111),
    dict(d=0.0, a=0.4318, alpha=0.0, m=17.4, r=(-0.3638, 0.006, 0.2275), I=(0.13, 0.524, 0.539),
         Jm=200e-6, G=107.815),
    dict(d=0.15005, a=0.0203, alpha=-math.pi / 2, m=4.8, r=(-0.0203, -0.0141, 0.070),
         I=(0.066, 0.086, 0.0125), Jm=200e-6, G=-53.7063),
    dict(d=0.4318, a=0.0, alpha=math.pi / 2, m=0.82, r=(0.0, 0.019, 0.0),
         I=(1.8e-3, 1.3e-3, 1.8e-3), Jm=33e-6, G=76.0364),
    dict(d=0.0, a=0.0, alpha=-math.pi / 2, m=0.34, r=(0.0, 0.0, 0.0), I=(0.3e-3, 0.4e-3, 0.3e-3),
         Jm=33e-6, G=71.923),
    dict(d=0.0, a=0.0, alpha=0.0, m=0.09, r=(0.0, 0.0, 0.032), I=(0.15e-3, 0.15e-3, 0.04e-3),
         Jm=33e-6, G=76.686),
)
# Link 1: the source gives m1 = 0 and only Iyy = 0.35 (about joint 1's axis), which is not a
# physical inertia. Its COM is the fixed point where frames 0 and 1 meet and it turns only about
# that axis, so neither a mass there nor Ixx, Izz enter any joint torque; we fill in m1 = 1 kg
# and Ixx = Izz = 0.35 kg·m² so that the inertia is positive definite (triangle inequality holds).
PUMA_LINK1_FILL = dict(m=1.0, I=(0.35, 0.35, 0.35))
PUMA_TOOL = 0.1  # tool0 along z6 beyond the flange (DH frame 6): our choice, not the source [m]
PUMA_RADIUS = 0.04  # of the drawn rods (visuals only) [m]

PAPER_NOTE = """fjr paper arm, from fjr's config/paper.yaml (the paper's case study):
     l1 = l2 = 1 m, m1 = m2 = 1 kg, lc1 = lc2 = 0.5 m, Izz = 1/12 kg m2 about the COM.
     Filled in (not in the paper; the planar motion does not see them): Iyy = Izz and
     Ixx = 1e-3 kg m2, so that each inertia is positive definite.
     Joints about z, motion in the x-y plane; frame "tip" at the end of link 2.
     K, Jr, motor and gravity (none) are in the config, not here. SI units, radians.
     Written by config/make_urdfs.py."""

PLANAR3_NOTE = """fjr 3-joint planar arm for a vertical plane, chosen for issue 11
     (no published source): uniform rods l = (0.5, 0.4, 0.3) m, m = (2, 1.5, 1) kg,
     COM at mid-length, Izz = Iyy = m l^2/12, Ixx = m r^2/2 with r = 3 cm (filled in: the
     planar motion does not see Ixx, Iyy). Joints about z, motion in the x-y plane: use
     gravity (0, -9.81, 0) m/s2. Frame "tip" at the end of link 3. SI units, radians.
     Written by config/make_urdfs.py."""

PUMA_NOTE = """Unimation PUMA 560, standard DH, kinematics and inertial parameters from P. Corke,
     Robotics Toolbox for MATLAB, models/mdl_puma560.m (params of 8/95; Corke &
     Armstrong-Helouvry ICRA 1994, after Armstrong, Khatib & Burdick ICRA 1986).
     URDF link i's frame is DH frame i-1 turned by q_i about z.
     Filled in: link 1 mass 1 kg and Ixx = Izz = 0.35 kg m2 (the source has m1 = 0 and
     (0, 0.35, 0)); they enter no joint torque. Frame "flange" is DH frame 6; "tool0" is
     0.1 m along its z (our choice). Use gravity (0, 0, -9.81) m/s2. SI units, radians.
     Written by config/make_urdfs.py."""


def _vec(v):
    return ' '.join(repr(float(x)) for x in v)


def _inertial(mass, com, rpy, ixx, iyy, izz):
    return (f'    <inertial>\n      <origin xyz="{_vec(com)}" rpy="{_vec(rpy)}"/>\n'
            f'      <mass value="{mass!r}"/>\n'
            f'      <inertia ixx="{ixx!r}" ixy="0.0" ixz="0.0" iyy="{iyy!r}" iyz="0.0" '
            f'izz="{izz!r}"/>\n    </inertial>\n')


def _link(name, inertial='', shapes=()):
    drawn = ''.join(f'    {shape}\n' for shape in shapes)
    return f'  <link name="{name}">\n{inertial}{drawn}  </link>\n'


def _joint(name, kind, parent, child, xyz, rpy=(0.0, 0.0, 0.0)):
    text = (f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>\n')
    if kind != 'fixed':
        text += ('    <axis xyz="0 0 1"/>\n'
                 '    <limit effort="1000" velocity="100" lower="-1000" upper="1000"/>\n')
    return text + '  </joint>\n'


def _header(robot, note):
    materials = ''.join(f'  {m}\n' for m in visuals.MATERIALS)
    return f'<?xml version="1.0"?>\n<!-- {note}\n-->\n<robot name="{robot}">\n{materials}'


def _shapes(end, radius):
    """A moving link's visuals: its joint's housing, a rod to `end` (the next joint) if apart."""
    far = any(abs(v) > 0.0 for v in end)
    return (visuals.housing(1.5 * radius), *((visuals.rod(end, radius),) if far else ()))


def planar_urdf(robot, note, lengths, masses, coms, izz, ixx, radius):
    """Planar serial arm: joints about z, link i along its x axis, frame `tip` at the end.

    Drawn as rods of `radius` [m].
    """
    parts = [_header(robot, note), _link('base_link', shapes=[visuals.base(3.0 * radius)])]
    parent, offset = 'base_link', 0.0
    for i, (length, m, c, iz, ix) in enumerate(zip(lengths, masses, coms, izz, ixx), start=1):
        parts.append(_joint(f'joint{i}', 'revolute', parent, f'link{i}', (offset, 0.0, 0.0)))
        parts.append(_link(f'link{i}', _inertial(m, (c, 0.0, 0.0), (0.0, 0.0, 0.0), ix, iz, iz),
                           _shapes((length, 0.0, 0.0), radius)))
        parent, offset = f'link{i}', length
    parts += [_joint('tip_joint', 'fixed', parent, 'tip', (offset, 0.0, 0.0)),
              _link('tip', shapes=[visuals.tip(1.5 * radius)]), '</robot>\n']
    return ''.join(parts)


def paper_arm():
    """URDF text of fjr's paper arm."""
    p = PAPER
    return planar_urdf('fjr_paper_arm', PAPER_NOTE, p['lengths'], p['masses'], p['coms'],
                       p['izz'], p['ixx'], p['radius'])


def planar3():
    """URDF text of the vertical 3-joint planar arm."""
    lengths, masses, r = PLANAR3['lengths'], PLANAR3['masses'], PLANAR3['radius']
    izz = tuple(m * length ** 2 / 12.0 for m, length in zip(masses, lengths))
    ixx = tuple(m * r ** 2 / 2.0 for m in masses)
    coms = tuple(length / 2.0 for length in lengths)
    return planar_urdf('fjr_planar3', PLANAR3_NOTE, lengths, masses, coms, izz, ixx, r)


def _rx(alpha, v):
    c, s = math.cos(alpha), math.sin(alpha)
    return (v[0], c * v[1] - s * v[2], s * v[1] + c * v[2])


def puma560():
    """URDF text of the PUMA 560: joint i+1 sits at DH frame i, i.e. (a_i, 0, d_i), Rx(alpha_i)."""
    r = PUMA_RADIUS
    parts = [_header('puma560', PUMA_NOTE), _link('base_link', shapes=[visuals.base(3.0 * r)])]
    parent, xyz, rpy = 'base_link', (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    for i, p in enumerate(PUMA560, start=1):
        parts.append(_joint(f'joint{i}', 'revolute', parent, f'link{i}', xyz, rpy))
        m, inertia = (PUMA_LINK1_FILL['m'], PUMA_LINK1_FILL['I']) if i == 1 else (p['m'], p['I'])
        rc = _rx(p['alpha'], p['r'])  # COM in URDF link i's frame (DH frame i-1 turned by q_i)
        com = (p['a'] + rc[0], rc[1], p['d'] + rc[2])
        nxt = (p['a'], 0.0, p['d'])  # the next joint (or the flange) in link i's frame
        parts.append(_link(f'link{i}', _inertial(m, com, (p['alpha'], 0.0, 0.0), *inertia),
                           _shapes(nxt, r)))
        parent, xyz, rpy = f'link{i}', nxt, (p['alpha'], 0.0, 0.0)
    tool = (0.0, 0.0, PUMA_TOOL)
    parts += [_joint('flange_joint', 'fixed', parent, 'flange', xyz, rpy),
              _link('flange', shapes=[visuals.rod(tool, r / 2.0)]),
              _joint('tool_joint', 'fixed', 'flange', 'tool0', tool),
              _link('tool0', shapes=[visuals.tip(r)]), '</robot>\n']
    return ''.join(parts)


def puma_rotor_inertia():
    """Reflected rotor inertias Jm·G² of the PUMA 560 joints [kg·m²] (same source)."""
    return tuple(p['Jm'] * p['G'] ** 2 for p in PUMA560)


PRESETS = {'paper_arm.urdf': paper_arm, 'planar3_vertical.urdf': planar3,
           'puma560.urdf': puma560}


def main():
    """Write the three files next to this script."""
    for name, make in PRESETS.items():
        (HERE / name).write_text(make(), encoding='utf-8')
        print('wrote', HERE / name)


if __name__ == '__main__':
    main()
