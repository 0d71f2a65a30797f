"""fjr_dlcc.coefficient.load_coefficients against eqs. 9–15 worked by hand on tiny trials.

Reference: the arithmetic written out in each test's comments, on three-sample Trials built
directly from the fjr_controller.trial.Trial dataclass. Tolerance: rel 1e-12 (the inputs are
decimal numbers, so the code and the hand arithmetic round differently in the last bits).
"""

import math

import numpy as np
import pytest

from fjr_controller.trial import Trial
from fjr_dlcc.coefficient import CoefficientError, load_coefficients
from fjr_sim.params import Motor
from fjr_sim.state import state_names

STATE_NAMES = state_names(2)

# u⁺ = 1 − 0.5·θ̇, u⁻ = −1 − 0.5·θ̇ (eq. 9 with k1 = tau_stall = 1, k2 = tau_stall/w_noload = 0.5)
MOTOR = Motor(tau_stall=1.0, w_noload=2.0)
T = [0.0, 0.5, 1.0]
M_REF = 0.5
REL = 1e-12
def make_trial(payload, tau_cmd, rotor_speeds=((0.0, 0.0),) * 3, tip_error=(0.0, 0.0, 0.0),
               reason='', complete=True):
    """A Trial with the given commanded torques (n × 2), rotor speeds (n × 2) and tip errors."""
    n = len(tau_cmd)
    state = np.zeros((n, len(STATE_NAMES)))
    state[:, STATE_NAMES.index('dth1')] = [s[0] for s in rotor_speeds]
    state[:, STATE_NAMES.index('dth2')] = [s[1] for s in rotor_speeds]
    tau_cmd = np.array(tau_cmd, dtype=float)
    tip_d = np.zeros((n, 3))
    return Trial(method='link_fl', payload=payload, model_payload=payload, gains=(),
                 t=np.array(T[:n]), state=state, measured=state, tau_cmd=tau_cmd,
                 tau=tau_cmd.copy(),
                 tip=tip_d.copy(), tip_d=tip_d, tip_error=np.array(tip_error, dtype=float),
                 orientation_error=np.zeros(n), joint_utilization=np.zeros((n, 2)),
                 reason=reason, complete=complete)


# No-load trial n: max|τ_n| = (0.3, 0.2) per joint; max Δ_n = 0.002 m.
NO_LOAD = make_trial(0.0, [[0.2, -0.1], [0.3, -0.2], [0.1, 0.1]],
                     tip_error=[0.0, 0.001, 0.002])
# Reference trial e (m_ref = 0.5 kg): max|τ_e| = (0.5, 0.4); max Δ_e = 0.006 m.
REFERENCE = make_trial(M_REF, [[0.3, -0.2], [0.5, -0.4], [0.2, 0.1]],
                       rotor_speeds=[(0.0, 0.0), (0.4, -0.2), (0.2, 0.0)],
                       tip_error=[0.0, 0.003, 0.006])
# By hand, at the reference trial's rotor speeds:
#   joint 1: θ̇ = (0, 0.4, 0.2) → u⁺ = (1, 0.8, 0.9), u⁻ = (−1, −1.2, −1.1)
#            τ_e = (0.3, 0.5, 0.2) ≥ 0 → τ_a = u⁺ − τ_e = (0.7, 0.3, 0.7)          (eqs. 10, 11)
#   joint 2: θ̇ = (0, −0.2, 0) → u⁺ = (1, 1.1, 1), u⁻ = (−1, −0.9, −1)
#            τ_e = (−0.2, −0.4, 0.1) → τ_a = (−(u⁻ − τ_e), −(u⁻ − τ_e), u⁺ − τ_e)
#                                          = (0.8, 0.5, 0.9)
#   growth of the peaks: joint 1 0.5 − 0.3 = 0.2, joint 2 0.4 − 0.2 = 0.2
#   c_a = τ_a / growth: joint 1 (3.5, 1.5, 3.5), joint 2 (4, 2.5, 4.5) → min 1.5, joint 1,
#         t = 0.5 s                                                                     (eq. 12)
#   c_p = (R_p − Δ_e) / (0.006 − 0.002) = (R_p − (0, 0.003, 0.006)) / 0.004           (eq. 13)
C_A = 1.5


def test_accuracy_binds():
    """R_p = 0.01 m: c_p = (2.5, 1.75, 1.0) → min 1.0 at t = 1 s < c_a = 1.5 → accuracy binds.

    Eq. 14: c = 1.0; eq. 15: m_load = 1.0 · 0.5 = 0.5 kg; capacity 0.5 + 0.5 = 1.0 kg.
    """
    r = load_coefficients(NO_LOAD, REFERENCE, MOTOR, 0.01, M_REF)
    assert r.c_actuator == pytest.approx(C_A, rel=REL)
    assert r.c_accuracy == pytest.approx(1.0, rel=REL)
    assert r.c == pytest.approx(1.0, rel=REL)
    assert (r.binding, r.joint, r.time_s) == ('accuracy', 0, 1.0)
    assert r.m_ref == M_REF
    assert r.extra_load == pytest.approx(0.5, rel=REL)
    assert r.dlcc == pytest.approx(1.0, rel=REL)


def test_actuator_binds():
    """R_p = 0.02 m: c_p = (5, 4.25, 3.5) → min 3.5 > c_a = 1.5 → the actuator binds.

    Eq. 14: c = 1.5 at joint 1, t = 0.5 s; eq. 15: m_load = 1.5 · 0.5 = 0.75 kg;
    capacity 0.5 + 0.75 = 1.25 kg.
    """
    r = load_coefficients(NO_LOAD, REFERENCE, MOTOR, 0.02, M_REF)
    assert r.c_accuracy == pytest.approx(3.5, rel=REL)
    assert r.c == pytest.approx(1.5, rel=REL)
    assert (r.binding, r.joint, r.time_s) == ('actuator', 1, 0.5)
    assert r.extra_load == pytest.approx(0.75, rel=REL)
    assert r.dlcc == pytest.approx(1.25, rel=REL)


def test_braking_side_of_the_band():
    """A negative torque close to u⁻ binds through the lower band (the module's eq. 11 reading).

    Joint 2 at t = 0.5 s: τ_e = −0.85, u⁻ = −0.9 → headroom −(u⁻ − τ_e) = 0.05; its peak grows
    from max|τ_n,2| = 0.2 to max|τ_e,2| = 0.85 → c_a = 0.05 / 0.65 at joint 2, t = 0.5 s.
    The paper's literal max{τ⁺, τ⁻} = τ⁺ = 1.1 + 0.85 = 1.95 would give 3.0, and signed maxima
    (max τ_e,2 = max τ_n,2 = 0.1, no growth) no bound at joint 2: both would let joint 1's
    1.5 bind instead.
    """
    reference = make_trial(M_REF, [[0.3, -0.2], [0.5, -0.85], [0.2, 0.1]],
                           rotor_speeds=[(0.0, 0.0), (0.4, -0.2), (0.2, 0.0)],
                           tip_error=[0.0, 0.003, 0.006])
    r = load_coefficients(NO_LOAD, reference, MOTOR, 0.02, M_REF)
    assert r.c_actuator == pytest.approx(0.05 / 0.65, rel=REL)
    assert (r.binding, r.joint, r.time_s) == ('actuator', 2, 0.5)
    assert r.dlcc == pytest.approx(M_REF * (1.0 + 0.05 / 0.65), rel=REL)


def test_reference_beyond_capacity_gives_negative_coefficient():
    """R_p = 0.004 m below Δ_e's peak: c_p = (0.004 − 0.006)/0.004 = −0.5 at t = 1 s.

    Eq. 15: m_load = −0.5 · 0.5 = −0.25 kg; capacity 0.5 − 0.25 = 0.25 kg.
    """
    r = load_coefficients(NO_LOAD, REFERENCE, MOTOR, 0.004, M_REF)
    assert r.c == pytest.approx(-0.5, rel=REL)
    assert r.binding == 'accuracy'
    assert r.extra_load == pytest.approx(-0.25, rel=REL)
    assert r.dlcc == pytest.approx(0.25, rel=REL)


def test_capacity_is_never_negative():
    """R_p = 0.001 m: c_p = (0.001 − 0.006)/0.004 = −1.25 → m_ref·(1 + c) < 0 → capacity 0."""
    r = load_coefficients(NO_LOAD, REFERENCE, MOTOR, 0.001, M_REF)
    assert r.c == pytest.approx(-1.25, rel=REL)
    assert r.dlcc == 0.0


def test_joint_whose_peak_does_not_grow_imposes_no_bound():
    """Joint 1's peak stays at 0.3 (no growth): its coefficient is ∞ and joint 2 binds.

    Joint 2 as in the hand example: c_a = (4, 2.5, 4.5) → min 2.5 at t = 0.5 s.
    """
    reference = make_trial(M_REF, [[0.3, -0.2], [0.2, -0.4], [0.2, 0.1]],
                           rotor_speeds=[(0.0, 0.0), (0.4, -0.2), (0.2, 0.0)],
                           tip_error=[0.0, 0.003, 0.006])
    r = load_coefficients(NO_LOAD, reference, MOTOR, 0.02, M_REF)
    assert r.c_actuator == pytest.approx(2.5, rel=REL)
    assert (r.binding, r.joint, r.time_s) == ('actuator', 2, 0.5)


def test_shrinking_peaks_give_infinity():
    """Peaks that fall with the load (torques and tip error): c_a = c_p = c = ∞, capacity ∞."""
    reference = make_trial(M_REF, [[0.1, -0.1], [0.2, -0.1], [0.1, 0.1]],
                           tip_error=[0.0, 0.001, 0.001])
    r = load_coefficients(NO_LOAD, reference, MOTOR, 0.01, M_REF)
    assert r.c_actuator == math.inf
    assert r.c_accuracy == math.inf
    assert r.c == math.inf
    assert r.dlcc == math.inf


def test_equal_trials_give_infinity():
    """Reference identical to the no-load trial: no peak grows, so nothing bounds the load."""
    r = load_coefficients(NO_LOAD, NO_LOAD, MOTOR, 0.01, M_REF)
    assert r.c_actuator == math.inf and r.c_accuracy == math.inf and r.dlcc == math.inf


@pytest.mark.parametrize('which', ['no_load', 'reference'])
@pytest.mark.parametrize(('reason', 'complete'), [
    ('diverged at t = 0.5 s: the state ran away', False),
    ('', False),  # ended early without a reason: still not a complete trial
])
def test_diverged_trials_raise(which, reason, complete):
    """A trial that did not reach the end of the path cannot be compared: CoefficientError."""
    bad = make_trial(0.0 if which == 'no_load' else M_REF, [[0.1, 0.1]] * 3, reason=reason,
                     complete=complete)
    trials = {'no_load': NO_LOAD, 'reference': REFERENCE, which: bad}
    with pytest.raises(CoefficientError, match='did not complete'):
        load_coefficients(trials['no_load'], trials['reference'], MOTOR, 0.01, M_REF)


def test_different_lengths_raise():
    """Trials of different sample counts are not compared sample by sample: CoefficientError."""
    short = make_trial(M_REF, [[0.3, -0.2], [0.5, -0.4]], rotor_speeds=[(0.0, 0.0)] * 2,
                       tip_error=[0.0, 0.003])
    with pytest.raises(CoefficientError, match='sample counts'):
        load_coefficients(NO_LOAD, short, MOTOR, 0.01, M_REF)
