"""The payload as a rigid body in the tip frame: mass, centre of mass, inertia (design.md §1).

`robot.payload_com` c [m] is the payload's centre of mass in `robot.tip_frame`;
`robot.payload_gyration` r [m] its radii of gyration about that centre along the tip frame's
axes (one value for all three, or three). A payload of mass m [kg] has the inertia m·diag(r²)
about its centre of mass, so it scales with the mass a search tries.

In the parameter vector (fjr_sim.arm.param_layout, slice 'payload') the body enters by its
inertial parameters about the tip frame's origin, in the tip frame's axes:

    [m, m·c (3), m·J (6)],   J = diag(r²) + (|c|²·I − c·cᵀ),   J as xx, yy, zz, xy, xz, yz

(mass [kg], first moment [kg·m], inertia [kg·m²]). With c and r fixed by the config they are m
times a constant vector, so p(m) = p(0) + m·(p(1) − p(0)) holds exactly (the payload
optimizer's premise). A vendor's payload (KUKA.Load, the UR payload chart: mass m, centre of
mass, Ixx, Iyy, Izz about the centre of mass along the flange axes) is entered as
payload_com = the centre of mass and payload_gyration = [√(Ixx/m), √(Iyy/m), √(Izz/m)].
"""

import numpy as np

BODY_SIZE = 10  # m, m·c (3), m·J (6)
INERTIA_ENTRIES = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))  # xx, yy, zz, xy, xz, yz


def radii(robot):
    """(r_x, r_y, r_z) [m] of robot.payload_gyration (one value is all three)."""
    r = robot.payload_gyration
    return r if isinstance(r, tuple) else (r,) * 3


def inertia_about_origin(com, gyration):
    """J [m²]: the inertia per kilogram about the tip frame's origin (3 × 3, tip frame axes)."""
    c = np.asarray(com, dtype=float)
    return np.diag(np.asarray(gyration, dtype=float) ** 2) + (c @ c) * np.eye(3) - np.outer(c, c)


def unit_body(robot):
    """[1, c, J entries]: the payload's inertial parameters for a mass of 1 kg (BODY_SIZE)."""
    J = inertia_about_origin(robot.payload_com, radii(robot))
    return np.concatenate([[1.0], np.asarray(robot.payload_com, dtype=float),
                           [J[i, j] for i, j in INERTIA_ENTRIES]])


def body_parameters(robot, mass):
    """[m, m·c, m·J] of a payload of `mass` [kg]: mass times unit_body, linear in the mass."""
    return mass * unit_body(robot)


def inertia_matrix(entries):
    """The symmetric 3 × 3 matrix of the six entries xx, yy, zz, xy, xz, yz (any array type)."""
    xx, yy, zz, xy, xz, yz = (entries[k] for k in range(6))
    return [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
