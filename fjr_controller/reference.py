"""References along the path: joint jets cached per sample, rotor reference, nominal torque.

The rotor reference comes from the flexible model's inverse dynamics: K·(th_d − q_d) = D·q̈_d + c,
so th_d = q_d + s/K, θ̇_d = q̇_d + ṡ/K, θ̈_d = q̈_d + s̈/K, and the nominal (exact feedforward)
torque is Jr·θ̈_d + s.
"""

import functools
from typing import NamedTuple

import numpy as np

from fjr_sim.clock import sample_count, sample_time
from fjr_sim.dynamics import ArmModel


class CachedReference:
    """`path.reference(t)`, precomputed at the control samples of the path (identical values)."""

    def __init__(self, path, period_ns):
        self.path = path
        count = sample_count(path.spec.duration, period_ns)
        self._cache = {}
        for k in range(count + 1):
            t = sample_time(k, period_ns)
            self._cache[t] = path.reference(t)
        self.times = np.array(list(self._cache))  # sample times [s]
        self.tips = np.array([path.tip(t) for t in self.times])  # desired tip there [m]

    def __call__(self, t):
        """Joint reference at t [s]."""
        cached = self._cache.get(t)
        return cached if cached is not None else self.path.reference(t)

    def samples(self):
        """(t, JointReference) at every control sample, in time order."""
        return self._cache.items()


class RotorReference(NamedTuple):
    """Desired rotor angles and derivatives, and the nominal torque; (joint 1, joint 2) pairs."""

    th: tuple  # [rad]
    dth: tuple  # [rad/s]
    ddth: tuple  # [rad/s²]
    tau: tuple  # nominal motor torque [N·m]


def rotor_reference(model, joint_reference):
    """Rotor reference of the flexible model `model` along one JointReference."""
    r = joint_reference
    s, ds, dds = model.spring_torque_jet(r.q, r.dq, r.ddq, r.d3q, r.d4q)
    K, Jr = model.K, model.Jr
    th = tuple(q + si / K for q, si in zip(r.q, s))
    dth = tuple(w + si / K for w, si in zip(r.dq, ds))
    ddth = tuple(a + si / K for a, si in zip(r.ddq, dds))
    tau = tuple(Jr * a + si for a, si in zip(ddth, s))
    return RotorReference(th, dth, ddth, tau)


class HoldAfterEnd:
    """A joint reference that, past the path's end T, holds the final pose at rest."""

    def __init__(self, reference, duration):
        self.reference, self.duration = reference, duration
        self.path = reference.path
        end = reference(duration)
        zero = (0.0, 0.0)
        self._hold = end._replace(dq=zero, ddq=zero, d3q=zero, d4q=zero)

    def __call__(self, t):
        """Joint reference at t [s]: the path's up to T, then the end pose with no motion."""
        return self.reference(t) if t <= self.duration else self._hold


@functools.lru_cache(maxsize=8)
def rotor_reference_table(robot, payload, reference):
    """{t: RotorReference} of the model ArmModel(robot, payload) at every sample of `reference`.

    Cached: trials whose controller model does not change (a model payload that is not the true
    one) share one table.
    """
    model = ArmModel(robot, payload)
    return {t: rotor_reference(model, r) for t, r in reference.samples()}
