"""Where a trial starts: on the path at t = 0, its velocity, springs per docs/design.md §1.

'design': the springs are in the state the controller's own design model predicts —
link_fl and rotor_fl: th = th_d, θ̇ = θ̇_d (flexible inverse dynamics); joint_fl:
th_i = q_i + D_ii·q̈_d,i/K, θ̇_i = q̇_i + D_ii·q⃛_d,i/K (its decoupled model); feedforward: unloaded.
'rest': unloaded springs (th = q, θ̇ = q̇) for every method, so the closed loops start with a
spring error they must first remove (an initial transient that raises torque and tip error).
"""

from fjr_controller.reference import rotor_reference
from fjr_sim.state import State


def initial_state(method, rule, model, reference0):
    """Initial State for `method` under `rule` ('design' | 'rest').

    `model` is the controller's design model, `reference0` the JointReference at t = 0.
    """
    r = reference0
    (q1, q2), (dq1, dq2) = r.q, r.dq
    if rule == 'rest' or method == 'feedforward':
        return State(q1, q2, q1, q2, dq1, dq2, dq1, dq2)
    if method in ('link_fl', 'rotor_fl'):
        rr = rotor_reference(model, r)
        return State(q1, q2, rr.th[0], rr.th[1], dq1, dq2, rr.dth[0], rr.dth[1])
    if method == 'joint_fl':
        d11, _, d22 = model.mass_matrix(q2)
        K = model.K
        return State(q1, q2, q1 + d11 * r.ddq[0] / K, q2 + d22 * r.ddq[1] / K,
                     dq1, dq2, dq1 + d11 * r.d3q[0] / K, dq2 + d22 * r.d3q[1] / K)
    raise ValueError(f'unknown controller.method {method!r}')
