"""The joint reference at every control sample, as the arrays the trial engine consumes.

R holds, per sample, the jet r = [q_d, q̇_d, q̈_d, q⃛_d, q⁗_d] (5n values); `tips` the desired
tip point (3) the accuracy constraint measures against; `rotations` the desired orientation of
the tip frame (3 × 3), the forward kinematics of q_d, which the orientation error is measured
against.
"""

import functools

import numpy as np

from fjr_sim import robot as robots
from fjr_sim.clock import sample_blocks, sample_count, sample_time
from fjr_sim.ik import arm_pose
from fjr_sim.params import ConfigError
from fjr_sim.path import BSplinePath, CartesianPath, JointPath, TaskPath


def desired_path(spec, robot):
    """The path object of a PathSpec for `robot`.

    A cartesian path of the polynomials x and y alone (no seed_q) on a planar two-joint arm
    keeps the analytic inverse (CartesianPath, the paper's); every other cartesian path is a
    TaskPath (numerical inverse kinematics).
    """
    chain = robots.robot_chain(robot)
    if spec.type == 'joint':
        return JointPath(spec, chain.joints)
    if spec.type == 'bspline':
        return BSplinePath(spec, chain.joints)
    if spec.analytic_planar:
        try:
            lengths = robots.planar_lengths(robot)
        except ConfigError as error:
            raise ConfigError(f'{error}, or give path.seed_q (numerical inverse kinematics: '
                              f"{chain.n} joint angles near the path's start)") from error
        return CartesianPath(spec, lengths)
    return TaskPath(spec, chain)


class CachedReference:
    """A path's joint reference precomputed at its control samples k = 0 … N."""

    def __init__(self, path, robot, period_ns):
        self.path = path
        self.duration = path.spec.duration
        self.period_ns = period_ns
        count = sample_count(self.duration, period_ns, path.spec.max_samples) + 1
        self.times = sample_time(np.arange(count, dtype=float), period_ns)  # [s]
        n = robots.joint_count(robot)
        pose = arm_pose(robots.robot_chain(robot))
        self.R = np.empty((5 * n, count))
        self.tips = np.zeros((count, 3))  # [m]
        self.rotations = np.empty((count, 3, 3))
        for start, t in sample_blocks(self.duration, period_ns, path.spec.max_samples):
            block = slice(start, start + len(t))
            jets = path.jets(t)
            self.R[:, block] = jets.reshape(5 * n, len(t))
            positions, self.rotations[block] = pose.frames(jets[0].T)
            if isinstance(path, CartesianPath):
                self.tips[block, :2] = np.column_stack(path.tip(t)[:2])
            elif isinstance(path, TaskPath):
                self.tips[block] = path.desired_tips(t, positions)
            else:
                self.tips[block] = robots.numeric(robot).tips(jets[0].T)
        self._hold = np.concatenate([self.R[:n, -1], np.zeros(4 * n)])
        self._robot = robot

    def poses_at(self, times):
        """(desired tips (k × 3) [m], tip-frame rotations (k × 3 × 3)) at path times (k) [s].

        Anywhere in [0, T], computed as at the samples.
        """
        t = np.asarray(times, dtype=float)
        q = self.path.jets(t)[0].T
        positions, rotations = arm_pose(robots.robot_chain(self._robot)).frames(q)
        if isinstance(self.path, CartesianPath):
            x, y, _ = self.path.tip(t)
            return np.column_stack([x, y, np.zeros_like(t)]), rotations
        if isinstance(self.path, TaskPath):
            return self.path.desired_tips(t, positions), rotations
        return robots.numeric(self._robot).tips(q), rotations

    def column(self, t):
        """The 5n jet at time t [s]: a sample's; past the end, the final pose at rest.

        Between samples (a controller clocked off the grid) the path is evaluated at t, its
        numerical inverse kinematics (if any) started from the sample before.
        """
        k = round(t * 1e9 / self.period_ns)
        if 0 <= k < len(self.times) and self.times[k] == t:
            return self.R[:, k]
        if t > self.duration:
            return self._hold
        before = max(0, min(int(np.searchsorted(self.times, t, side='right')) - 1,
                            len(self.times) - 1))
        return np.concatenate(self.path.reference(t, (self.times[before], self.R[:, before])))


@functools.lru_cache(maxsize=8)
def path_reference(path_spec, robot, period_ns):
    """The desired path and its reference cached at the control samples.

    Building it checks every sample (each block's `jets` refuses the path at its first bad
    sample): PathError before any trial.
    """
    return CachedReference(desired_path(path_spec, robot), robot, period_ns)
