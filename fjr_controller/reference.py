"""The joint reference at every control sample, as the arrays the trial engine consumes.

R holds, per sample, the jet r = [q_d, q̇_d, q̈_d, q⃛_d, q⁗_d] (5n values); `tips` the desired
tip point (3) the accuracy constraint measures against.
"""

import functools

import numpy as np

from fjr_sim import robot as robots
from fjr_sim.clock import sample_blocks, sample_count, sample_time
from fjr_sim.path import CartesianPath, JointPath


def desired_path(spec, robot):
    """The path object of a PathSpec for `robot` (cartesian needs a planar two-joint arm)."""
    if spec.type == 'cartesian':
        return CartesianPath(spec, robots.planar_lengths(robot))
    return JointPath(spec, robots.robot_chain(robot).joints)


class CachedReference:
    """A path's joint reference precomputed at its control samples k = 0 … N."""

    def __init__(self, path, robot, period_ns):
        self.path = path
        self.duration = path.spec.duration
        self.period_ns = period_ns
        count = sample_count(self.duration, period_ns, path.spec.max_samples) + 1
        self.times = sample_time(np.arange(count, dtype=float), period_ns)  # [s]
        n = robots.joint_count(robot)
        self.R = np.empty((5 * n, count))
        self.tips = np.zeros((count, 3))  # [m]
        for start, t in sample_blocks(self.duration, period_ns, path.spec.max_samples):
            block = slice(start, start + len(t))
            jets = path.jets(t)
            self.R[:, block] = jets.reshape(5 * n, len(t))
            if isinstance(path, CartesianPath):
                self.tips[block, :2] = np.column_stack(path.tip(t)[:2])
            else:
                self.tips[block] = robots.numeric(robot).tips(jets[0].T)
        self._hold = np.concatenate([self.R[:n, -1], np.zeros(4 * n)])
        self._robot = robot

    def tips_at(self, times):
        """Desired tip points (k × 3) [m] at path times (k) [s] anywhere in [0, T]."""
        t = np.asarray(times, dtype=float)
        if isinstance(self.path, CartesianPath):
            x, y, _ = self.path.tip(t)
            return np.column_stack([x, y, np.zeros_like(t)])
        return robots.numeric(self._robot).tips(self.path.jets(t)[0].T)

    def column(self, t):
        """The 5n jet at time t [s]: a sample's; past the end, the final pose at rest.

        Between samples (a controller clocked off the grid) the path is evaluated at t.
        """
        k = round(t * 1e9 / self.period_ns)
        if 0 <= k < len(self.times) and self.times[k] == t:
            return self.R[:, k]
        if t > self.duration:
            return self._hold
        return np.concatenate(self.path.reference(t))


@functools.lru_cache(maxsize=8)
def path_reference(path_spec, robot, period_ns):
    """Validated desired path and its reference cached at the control samples."""
    path = desired_path(path_spec, robot)
    path.validate(period_ns)
    return CachedReference(path, robot, period_ns)
