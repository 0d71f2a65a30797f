"""What the controller node does with each state it gets, without ROS (pure).

The law (fjr_controller.trial.Controller) follows one reference from the first state after a
reset, in the time of that state's stamps:

* `path`: the configured path from t = 0, then its final pose at rest (the simulated trials);
* `hold`: rest at `hold_pose`, or, if none is given, where the arm comes to rest from the
  first state (fjr_controller.plan.Stop: the hold mode of a real arm, before a run, after it,
  and when one is aborted); on a real arm, from `hold_from` if given: a state (stamp, x) the
  controller had before the reset, so that the Stop (about 1 ms of Python, 10 ms the first
  time in a process) is built outside the loop, not at the first state of the hold;
* `plan`: the approach from rest at `plan_start`, the path, the stop, then hold
  (fjr_controller.plan: a run on a real arm).

On a real arm (`hardware`) each command is clamped to the motor band at the measured rotor
speed (the motors cannot give more; the clamps are counted), and the law's own torque is kept:
a verdict judges the commanded torque, not what the band let through.

With controller.predict_steps = p the law acts on the state its model predicts p periods on
(fjr_controller.predictor). In the simulated lockstep a stamp is the sample's time (a sensing
delay makes the measurement older than it), so the prediction is the state now; on a real arm a
stamp is the measurement's time and a command acts from the next period, so the law also looks
p periods ahead on the reference: t + p·period.
"""

import math
from typing import NamedTuple

import numpy as np

from fjr_controller.plan import Hold, Plan, Stop
from fjr_controller.predictor import Predictor
from fjr_controller.trial import torque_reason
from fjr_sim.motor_band import band
from fjr_sim.params import ConfigError
from fjr_sim.state import state_slices

REFERENCES = ('path', 'hold', 'plan')


class LawRefusedError(Exception):
    """The law gives no command for a state: `reason`, and its non-finite `torque` if any."""

    def __init__(self, reason, torque=None):
        super().__init__(reason)
        self.reason, self.torque = reason, torque


class Answer(NamedTuple):
    """The command for one state."""

    law: tuple  # the law's torque [N·m]
    command: tuple  # what is sent: the law's, clamped to the band on a real arm [N·m]
    clamped: bool  # the band changed it


class Follower:
    """The law of `setup` (fjr_controller.trial.TrialSetup) following reference `kind`."""

    def __init__(self, setup, kind, hold_pose=(), plan_start=(), plan_durations=(),
                 hardware=False, hold_from=None):
        n = setup.chain.n
        if kind not in REFERENCES:
            raise ConfigError(f'reference = {kind!r} is not one of '
                              f'{", ".join(map(repr, REFERENCES))}')
        for name, values, size in (('hold_pose', hold_pose, n), ('plan_start', plan_start, n),
                                   ('plan_durations', plan_durations, 2)):
            if values and (len(values) != size or not np.all(np.isfinite(values))):
                raise ConfigError(f'{name} needs {size} finite values, got {list(values)}')
        if plan_durations and min(plan_durations) <= 0.0:
            raise ConfigError(f'plan_durations must be positive [s], got {list(plan_durations)}')
        self.law, self.hardware = setup.law, hardware
        self.plan = None
        if kind == 'plan':
            if not plan_start:
                raise ConfigError('reference = plan needs plan_start: the link angles the arm '
                                  'rests at [rad]')
            self.plan = Plan(setup.config, setup.model_payload, plan_start,
                             tuple(plan_durations) or None)
            self.law.reference = self.plan
        elif kind == 'hold' and hold_pose:
            self.law.reference = Hold(hold_pose)
        self._hold_at_first = kind == 'hold' and not hold_pose
        self._config, self._payload = setup.config, setup.model_payload
        self.t0 = None  # stamp of the first state [ns]
        if self._hold_at_first and hardware and hold_from is not None:
            self.t0, x = hold_from
            self.law.reference = Stop(self._config, self._payload, x)
            self._hold_at_first = False
        self.predictor = Predictor(setup)
        self._ahead_s = self.predictor.steps * setup.period_ns / 1e9 if hardware else 0.0
        self._motor, self._dth = setup.motor, state_slices(n)[3]

    def answer(self, stamp_ns, x):
        """The Answer to state x stamped `stamp_ns`; LawRefusedError if the law gives none."""
        if self.t0 is None:
            self.t0 = stamp_ns
            if self._hold_at_first:
                self.law.reference = Stop(self._config, self._payload, x)
        t = (stamp_ns - self.t0) / 1e9 + self._ahead_s
        try:
            tau = self.law.torque(t, self.predictor.ahead(x))
        except (ArithmeticError, ValueError) as error:
            raise LawRefusedError(f'the law failed at t = {t:.6g} s: {error}') from None
        if not all(map(math.isfinite, tau)):
            raise LawRefusedError(torque_reason(tau), tau)
        if not self.hardware:
            self.predictor.sent(tau)
            return Answer(tau, tau, False)
        lo, hi = band(self._motor, np.asarray(x[self._dth]))
        command = tuple(np.minimum(np.maximum(tau, lo), hi).tolist())
        self.predictor.sent(command)
        return Answer(tau, command, command != tau)
