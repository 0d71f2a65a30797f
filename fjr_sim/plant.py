"""The simulated plant: true arm model, motor band, zero-order hold, and its sensors.

Both the pure trial loop and the ROS plant node step this object, so they integrate and measure
identically.
"""

import math

from fjr_sim.dynamics import ArmModel
from fjr_sim.integrate import advance
from fjr_sim.motor import apply_band
from fjr_sim.params import Sensing
from fjr_sim.sensing import Sensor
from fjr_sim.state import State

EXACT_SENSING = Sensing()


class Plant:
    """The arm carrying `payload` [kg], advanced one control period (`period_ns` [ns]) per step.

    `robot` (the true arm, fjr_sim.truth), `motor`, `spec` and `sensing` are the Robot, Motor,
    PlantSpec and Sensing of fjr_sim.params.
    """

    def __init__(self, robot, motor, spec, payload, period_ns, x0, sensing=EXACT_SENSING):
        self.model = ArmModel(robot, payload)
        self.motor = motor
        self.spec = spec
        self.period = period_ns / 1e9
        self.state = State(*x0)
        self.steps = 0
        self.sensor = Sensor(sensing)

    def measurement(self):
        """What the sensors give the controller at the current step (fjr_sim.sensing)."""
        return self.sensor.measure(self.steps, self.state)

    def applied_torque(self, tau1, tau2):
        """Torques [N·m] the motors give for commanded ones at the current rotor speeds."""
        s = self.state
        return apply_band(self.motor, tau1, s.dth1), apply_band(self.motor, tau2, s.dth2)

    def step(self, tau1, tau2):
        """Hold commanded torques [N·m], clipped to the band, over one period; return applied."""
        applied = self.applied_torque(tau1, tau2)
        self.state = State._make(advance(self.model, self.state, *applied, self.period,
                                         self.spec.substeps))
        self.steps += 1
        return applied

    def runaway(self):
        """Why the state counts as diverged (non-finite or runaway), or '' if it does not."""
        s = self.state
        a, w = self.spec.runaway_angle, self.spec.runaway_speed
        q1, q2, th1, th2, dq1, dq2, dth1, dth2 = s
        if (-a <= q1 <= a and -a <= q2 <= a and -a <= th1 <= a and -a <= th2 <= a
                and -w <= dq1 <= w and -w <= dq2 <= w and -w <= dth1 <= w and -w <= dth2 <= w):
            return ''  # the common case; NaN and ±inf fail these comparisons and go on below
        for name, value in zip(s._fields, s):
            if not math.isfinite(value):
                return f'{name} is not finite ({value!r})'
        for name in ('q1', 'q2', 'th1', 'th2'):
            if abs(getattr(s, name)) > self.spec.runaway_angle:
                return f'|{name}| > plant.runaway_angle = {self.spec.runaway_angle:g} rad'
        for name in ('dq1', 'dq2', 'dth1', 'dth2'):
            if abs(getattr(s, name)) > self.spec.runaway_speed:
                return f'|{name}| > plant.runaway_speed = {self.spec.runaway_speed:g} rad/s'
        return ''


def divergence_reason(t, detail):
    """The verdict text of a trial that diverged at time t [s]."""
    return f'diverged at t = {t:.6g} s: {detail}'
