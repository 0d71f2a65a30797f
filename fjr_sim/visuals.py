"""Simple URDF <visual> shapes, so that RViz and Foxglove draw fjr's arms (no ROS).

A base box, a housing along each joint's axis (z), a rod from each link's origin to the next
joint, a sphere at the tip frame (where the payload sits). Each element is one line of XML;
the colours are URDF materials defined once, at the top of the robot (MATERIALS). Visuals
change no dynamics: fjr (fjr_sim.urdf, adam-robotics) and Pinocchio read joints and inertials
only (test/test_urdf.py checks the presets' dynamics against Pinocchio with them).
"""

import math

MATERIALS = ('<material name="fjr_base"><color rgba="0.3 0.3 0.35 1.0"/></material>',
             '<material name="fjr_link"><color rgba="0.95 0.55 0.1 1.0"/></material>',
             '<material name="fjr_joint"><color rgba="0.2 0.4 0.8 1.0"/></material>',
             '<material name="fjr_tip"><color rgba="0.85 0.1 0.1 1.0"/></material>')


def _vec(v):
    return ' '.join(repr(float(x)) for x in v)


def _visual(geometry, material, xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)):
    return (f'<visual><origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/><geometry>{geometry}'
            f'</geometry><material name="{material}"/></visual>')


def rod(end, radius):
    """A cylinder of `radius` [m] from the link frame's origin to point `end` (x, y, z) [m]."""
    x, y, z = (float(v) for v in end)
    length = math.sqrt(x * x + y * y + z * z)
    if not length > 0.0:
        raise ValueError(f'a rod to {end} has no length')
    # The cylinder's axis is its z: turn it onto `end` by pitch about y, then yaw about z.
    rpy = (0.0, math.atan2(math.hypot(x, y), z), math.atan2(y, x))
    return _visual(f'<cylinder radius="{radius!r}" length="{length!r}"/>', 'fjr_link',
                   (x / 2.0, y / 2.0, z / 2.0), rpy)


def housing(radius):
    """A cylinder along the joint axis z at the link frame's origin (radius, length 4·radius)."""
    return _visual(f'<cylinder radius="{radius!r}" length="{4.0 * radius!r}"/>', 'fjr_joint')


def base(size):
    """A cube of edge `size` [m] centred on the base link's origin."""
    return _visual(f'<box size="{_vec((size,) * 3)}"/>', 'fjr_base')


def tip(radius):
    """A sphere of `radius` [m] at the tip frame's origin."""
    return _visual(f'<sphere radius="{radius!r}"/>', 'fjr_tip')
