"""A task's ends as joint angles: as given, or solved from tip poses by inverse kinematics.

A tip pose (task.tip_start, task.tip_end: the values of task.tip_coordinates) is solved as the
start of a cartesian path is (fjr_sim.ik.TaskSolver.start: damped least squares from
task.seed_q, then Newton; with fewer coordinates than joints, the angles nearest to the seed).
A coordinate the arm cannot move (z of a planar arm) must have the value it keeps and is left
out of the solve, as fjr_sim.path.TaskPath does. Every refusal names its key.
"""

import numpy as np

from fjr_sim import ik
from fjr_sim import robot as robots
from fjr_sim.coordinates import ANGLES, COORDINATES
from fjr_sim.params import ConfigError
from fjr_sim.path import FIXED_TOLERANCE
from fjr_sim.task_spec import ENDS

SAME_RAD = 1e-9  # the ends of a task closer than this in every joint are one configuration


def _unit(coordinate):
    return 'rad' if coordinate in ANGLES else 'm'


def pose_text(coordinates, values):
    """'(x = 1.05 m, y = 1.05 m)'."""
    return '(' + ', '.join(f'{c} = {v:.6g} {_unit(c)}' for c, v in zip(coordinates, values)) + ')'


def joint_angles(robot, spec):
    """(q_start, q_end) [rad] of the TaskSpec `spec` for `robot`; ConfigError naming the key."""
    if not spec.given:
        raise ConfigError('the configuration has no task: set task.q_start, task.q_end '
                          '[rad] and task.duration [s] (config/paper_task.yaml is one)')
    chain = robots.robot_chain(robot)
    n = chain.n
    for name in ('q_start', 'q_end', 'seed_q'):
        values = getattr(spec, name)
        if values and len(values) != n:
            raise ConfigError(f'task.{name} has {len(values)} values; the arm has {n} joints '
                              f'({", ".join(chain.joints)}): give one angle per joint, in '
                              'chain order')
    ends = [np.array(getattr(spec, joints)) if getattr(spec, joints)
            else tip_joint_angles(chain, spec, tip) for joints, tip in ENDS]
    if np.max(np.abs(ends[1] - ends[0])) <= SAME_RAD:
        raise ConfigError(f'the task starts and ends at the same joint angles ({_angles(ends[0])} '
                          'rad): a rest-to-rest task needs a motion')
    return ends[0], ends[1]


def tip_joint_angles(chain, spec, name):
    """The joint angles [rad] near spec.seed_q whose tip frame has the pose task.<name>."""
    pose = ik.arm_pose(chain)
    given = dict(zip(spec.tip_coordinates, getattr(spec, name)))
    seed = np.array(spec.seed_q)
    at_seed = pose.pose(seed)[0]
    cannot = pose.immovable
    for c in (c for c in spec.tip_coordinates if c in cannot):
        kept = float(at_seed[COORDINATES.index(c)])
        difference = given[c] - kept
        if c in ANGLES:
            difference = float(ik.wrapped(difference))
        if not abs(difference) <= FIXED_TOLERANCE:
            raise ConfigError(f'task.{name}: {c} = {given[c]:.6g} {_unit(c)}, but the arm cannot '
                              f'move its tip frame in {c}: it stays at {kept:.6g} {_unit(c)} '
                              '(give that value, or leave it out of task.tip_coordinates)')
    free = tuple(c for c in COORDINATES if c in given and c not in cannot)
    if not free:
        raise ConfigError(f'task.tip_coordinates ({", ".join(spec.tip_coordinates)}): the arm '
                          'cannot move its tip frame in any of them; give one it can move')
    if len(free) > chain.n:
        raise ConfigError(f'task.tip_coordinates constrains {len(free)} coordinates the arm can '
                          f'move ({", ".join(free)}) but the arm has {chain.n} joints: leave out '
                          f'{len(free) - chain.n} of them')
    target = [given[c] for c in free]
    q = ik.task_solver(chain, free).start(target, seed)
    if q is None:
        raise ConfigError(f'task.{name} = {pose_text(free, target)} is out of reach: no joint '
                          f'angles near task.seed_q = {_angles(seed)} rad reach it (out of the '
                          'workspace, or a seed_q too far from it)')
    return q


def _angles(q):
    return '[' + ', '.join(f'{v:.6g}' for v in q) + ']'
