"""The paper's load-coefficient method (eqs. 12–15): DLCC from a no-load and a reference trial.

Both trials run the same controller along the same path, one with no payload (n) and one with
the reference mass m_ref (e), and are compared sample by sample (j):

    eq. 10  τ⁺ = u⁺(θ̇_e) − τ_e,  τ⁻ = u⁻(θ̇_e) − τ_e       (headroom at the reference trial)
    eq. 11  τ_a = τ⁺ where τ_e ≥ 0, else −τ⁻
    eq. 12  c_a = min over joints i and samples j of τ_a / (max_j |τ_e,i| − max_j |τ_n,i|)
    eq. 13  c_p,j = (R_p − Δ_e,j) / (max Δ_e − max Δ_n)
    eq. 14  c = min(c_a, c_p)
    eq. 15  m_load = c·m_e

Readings where the paper is loose: eq. 11 literally takes max{τ⁺, τ⁻}, which is always τ⁺ and
ignores braking; we take the headroom on the side the torque acts. Eq. 12's maxima are of
|τ| per joint. The paper's m_e is the end-effector mass already carried in the reference trial,
so eq. 15 gives the load beyond it: the payload capacity is m_ref + c·m_ref. A joint or the tip
whose peak does not grow with the load imposes no bound (its coefficient is infinite).
"""

from dataclasses import dataclass
import math

import numpy as np

from fjr_sim.motor_band import band
from fjr_sim.robot import motor_vector
from fjr_sim.state import rotor_speeds


class CoefficientError(ValueError):
    """The two trials cannot be compared (diverged, or of different lengths)."""


@dataclass(frozen=True)
class CoefficientResult:
    """Load coefficients and the DLCC they extrapolate to."""

    c: float  # eq. 14 [-]
    c_actuator: float  # eq. 12 [-]
    c_accuracy: float  # eq. 13 [-]
    m_ref: float  # reference mass m_e [kg]
    binding: str  # 'actuator' | 'accuracy'
    joint: int  # 1 … n for the actuator, 0 for accuracy
    time_s: float  # sample where the binding coefficient is smallest [s]

    @property
    def extra_load(self):
        """Eq. 15, m_load = c·m_e: load beyond the reference mass [kg]."""
        return self.c * self.m_ref

    @property
    def dlcc(self):
        """Payload capacity m_ref + c·m_ref [kg] (never below zero)."""
        return max(0.0, self.m_ref + self.extra_load)


def _safe_ratio(numerator, denominator):
    if denominator <= 0.0:
        return np.full_like(numerator, math.inf)
    return numerator / denominator


def load_coefficients(no_load, reference, motor, r_p, m_ref):
    """Eqs. 10–15 from Trials `no_load` (payload 0) and `reference` (payload m_ref [kg])."""
    for name, trial in (('no-load', no_load), ('reference', reference)):
        if trial.diverged or not trial.complete:
            raise CoefficientError(f'the {name} trial did not complete: {trial.reason}')
    if len(no_load.t) != len(reference.t):
        raise CoefficientError('the no-load and reference trials have different sample counts')
    n = reference.n
    tau_e = reference.tau_cmd
    lo, hi = band(motor_vector(motor, n), rotor_speeds(reference.state))  # eq. 9, reference
    headroom_up = hi - tau_e  # eq. 10, τ⁺
    headroom_down = lo - tau_e  # eq. 10, τ⁻
    tau_a = np.where(tau_e >= 0.0, headroom_up, -headroom_down)  # eq. 11
    growth = np.max(np.abs(tau_e), axis=0) - np.max(np.abs(no_load.tau_cmd), axis=0)
    c_a = np.column_stack([_safe_ratio(tau_a[:, i], growth[i]) for i in range(n)])  # eq. 12
    ka, ia = np.unravel_index(int(np.argmin(c_a)), c_a.shape)
    c_p = _safe_ratio(r_p - reference.tip_error,
                      float(np.max(reference.tip_error) - np.max(no_load.tip_error)))  # eq. 13
    kp = int(np.argmin(c_p))
    c_actuator, c_accuracy = float(c_a[ka, ia]), float(c_p[kp])
    if c_actuator <= c_accuracy:  # eq. 14
        return CoefficientResult(c_actuator, c_actuator, c_accuracy, m_ref, 'actuator',
                                 int(ia) + 1, float(reference.t[ka]))
    return CoefficientResult(c_accuracy, c_actuator, c_accuracy, m_ref, 'accuracy', 0,
                             float(reference.t[kp]))
