"""A trial's verdict on the DLCC constraints (paper §4), and its summary in plain values.

actuator: at every control sample each joint's commanded torque lies in its motor's torque–speed
band (utilization ≤ 1); accuracy: the tip is within R_p of the desired point. A trial that
diverged fails whatever its recorded samples show. The orientation error (the angle of the tip
frame's rotation from its desired one) is reported beside them, not a constraint. `summary` is
the one description of a trial and its verdict: the trial command prints it, the study's
summary.json lists it, and the supervisor writes its verdict into each recording.
"""

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ConstraintResult:
    """How one constraint fares on a trial, at its tightest sample."""

    name: str  # 'actuator' | 'accuracy'
    passed: bool
    worst: float  # max utilization [-] or max tip error [m]
    limit: float  # 1 or R_p [m]
    time_s: float  # where it is tightest [s]
    joint: int  # 1 … n for the actuator, 0 for accuracy (the tip)

    @property
    def margin(self):
        """Limit − worst: how much room is left (negative: violated) [-] or [m]."""
        return self.limit - self.worst

    @property
    def ratio(self):
        """Worst / limit: > 1 when violated [-]."""
        return self.worst / self.limit


@dataclass(frozen=True)
class Verdict:
    """Both constraints on a trial, and which one binds."""

    actuator: ConstraintResult
    accuracy: ConstraintResult
    diverged: bool
    reason: str

    @property
    def passed(self):
        """Both constraints hold on every sample and the trial reached the end of the path."""
        return self.actuator.passed and self.accuracy.passed and not self.diverged

    @property
    def binding(self):
        """The violated constraint with the larger ratio; if none is, the tighter one."""
        failed = [c for c in (self.actuator, self.accuracy) if not c.passed]
        return max(failed or (self.actuator, self.accuracy), key=lambda c: c.ratio)


def _nan_to_inf(values):
    return np.where(np.isnan(values), np.inf, values)


def actuator_constraint(trial):
    """Max utilization over samples and joints, with the joint and time where it occurs."""
    u = _nan_to_inf(trial.joint_utilization)
    k, joint = np.unravel_index(int(np.argmax(u)), u.shape)
    worst = float(u[k, joint])
    return ConstraintResult('actuator', worst <= 1.0, worst, 1.0, float(trial.t[k]),
                            int(joint) + 1)


def accuracy_constraint(trial, r_p):
    """Max tip error over samples against R_p [m], with the time where it occurs."""
    e = _nan_to_inf(trial.tip_error)
    k = int(np.argmax(e))
    worst = float(e[k])
    return ConstraintResult('accuracy', worst <= r_p, worst, float(r_p), float(trial.t[k]), 0)


def orientation_extreme(trial):
    """(largest orientation error [rad], its time [s]); non-finite values count as inf."""
    e = _nan_to_inf(trial.orientation_error)
    k = int(np.argmax(e))
    return float(e[k]), float(trial.t[k])


def evaluate(trial, r_p):
    """Verdict of a trial against the actuator band and the allowed deviation R_p [m]."""
    return Verdict(actuator_constraint(trial), accuracy_constraint(trial, r_p),
                   trial.diverged or not trial.complete, trial.reason)


VERDICT_FIELDS = ('passed', 'binding', 'max_utilization', 'utilization_joint',
                  'utilization_time_s', 'max_tip_error_m', 'tip_error_time_s', 'diverged',
                  'reason')


def summary(trial, verdict):
    """The trial (method, payload, gains, samples) and its verdict (VERDICT_FIELDS), plain values.

    A non-finite worst value (a diverged trial) stays inf; JSON writers turn it into null.
    Beside the verdict: the largest orientation error and its time.
    """
    orientation, orientation_time = orientation_extreme(trial)
    return {
        'method': trial.method, 'payload_kg': trial.payload,
        'model_payload_kg': trial.model_payload, 'gains': list(trial.gains),
        'samples': len(trial.t), 'passed': verdict.passed, 'binding': verdict.binding.name,
        'max_utilization': verdict.actuator.worst, 'utilization_joint': verdict.actuator.joint,
        'utilization_time_s': verdict.actuator.time_s,
        'max_tip_error_m': verdict.accuracy.worst, 'tip_error_time_s': verdict.accuracy.time_s,
        'diverged': verdict.diverged, 'reason': verdict.reason,
        'max_orientation_error_rad': orientation, 'orientation_error_time_s': orientation_time,
    }
