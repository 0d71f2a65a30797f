"""The 9th-order rest-to-rest polynomial of a task, and its largest payload on the motor band.

    q(t) = q_start + (q_end − q_start)·P(t/T),   P(τ) = 126τ⁵ − 420τ⁶ + 540τ⁷ − 315τ⁸ + 70τ⁹

is the lowest-degree polynomial with q̇ … q⁗ zero at both ends (rest, and a torque that joins
the holding torque continuously). fjr_dlcc.optimize starts from it and reports its payload
beside the optimum's.

Its payload: the largest m for which, at every control sample t_k = k·h (k = 0 … N), the
torque the flexible inverse dynamics asks, τ = Jr·(q̈ + s̈/K) + s, lies in the band of eq. 9 at
the rotor speed θ̇ = q̇ + ṡ/K: what link_fl and rotor_fl command along the path with an exact
model. Found by bisection on m, assuming (as the DLCC search does) that a heavier payload never
fits where a lighter one does not.
"""

from typing import NamedTuple

import numpy as np

from fjr_controller import plan
from fjr_sim import robot as robots
from fjr_sim.arm import param_layout
from fjr_sim.clock import sample_count, sample_time

COEFFICIENTS = (0.0, 0.0, 0.0, 0.0, 0.0, 126.0, -420.0, 540.0, -315.0, 70.0)  # P, ascending
TOLERANCE = 1e-4  # bisection tolerance on the payload [kg]
LARGEST = 1e6  # a payload the bracket search gives up at [kg]


def jets(q_start, q_end, duration, t):
    """(q, q̇, q̈, q⃛, q⁗) of the polynomial at times t [s]: (5, n, len(t)) [rad, rad/s, …]."""
    q_start, q_end = np.asarray(q_start, dtype=float), np.asarray(q_end, dtype=float)
    tau = np.asarray(t, dtype=float) / duration
    coefficients = list(COEFFICIENTS)
    out = np.empty((5, len(q_start), len(tau)))
    for order in range(5):
        value = np.polynomial.polynomial.polyval(tau, coefficients) / duration ** order
        out[order] = (q_end - q_start)[:, None] * value[None, :]
        coefficients = [i * c for i, c in enumerate(coefficients)][1:]
    out[0] += q_start[:, None]
    return out


class Motion(NamedTuple):
    """A motion's states (samples × 4n, fjr_sim.state layout) and commanded torques [N·m]."""

    times: np.ndarray  # (samples,) [s]
    states: np.ndarray
    torques: np.ndarray  # (samples × n): τ(t_k) of the flexible inverse dynamics


def motion(config, q_start, q_end, duration, payload):
    """The polynomial's motion with `payload` [kg] at the control samples of `config`."""
    period_ns = config.controller.period_ns
    count = sample_count(duration, period_ns, config.path.max_samples) + 1
    t = sample_time(np.arange(count, dtype=float), period_ns)
    jet = jets(q_start, q_end, duration, t)
    p = robots.parameters(config.robot, payload)
    n = jet.shape[1]
    layout = param_layout(n)
    K, Jr = p[layout['K']], p[layout['Jr']]
    s, ds, dds = robots.numeric(config.robot).inverse_dynamics_jets(jet.transpose(2, 0, 1), p)
    q, dq, ddq = jet[0].T, jet[1].T, jet[2].T
    states = np.hstack([q, q + s / K, dq, dq + ds / K])
    return Motion(t, states, Jr * (ddq + dds / K) + s)


def utilization(config, q_start, q_end, duration, payload):
    """The largest motor utilization [-] along the polynomial at the control samples (≤ 1: fits).

    fjr_controller.plan.utilization: eq. 9 at the reference rotor speed, for the torque the
    flexible inverse dynamics asks, with `payload` [kg].
    """
    period_ns = config.controller.period_ns
    count = sample_count(duration, period_ns, config.path.max_samples) + 1
    t = sample_time(np.arange(count, dtype=float), period_ns)
    return plan.utilization(config.robot, config.motor, payload,
                            jets(q_start, q_end, duration, t).transpose(2, 0, 1))


class PolynomialPayload(NamedTuple):
    """The polynomial's largest payload [kg] (None: infeasible unloaded) and its utilization."""

    payload: float
    utilization_unloaded: float  # [-]
    steps: int  # bisection steps


def largest_payload(config, q_start, q_end, duration, tolerance=TOLERANCE):
    """The polynomial's largest payload on the band, by bisection to `tolerance` [kg]."""

    def fits(m):
        return utilization(config, q_start, q_end, duration, m) <= 1.0

    unloaded = utilization(config, q_start, q_end, duration, 0.0)
    if unloaded > 1.0:
        return PolynomialPayload(None, unloaded, 0)
    lo, hi, steps = 0.0, 1.0, 0
    while fits(hi):
        lo, hi = hi, 2.0 * hi
        if hi > LARGEST:
            raise ValueError(f'the polynomial carries more than {LARGEST:g} kg: check the motor')
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        steps += 1
        if fits(mid):
            lo = mid
        else:
            hi = mid
    return PolynomialPayload(lo, unloaded, steps)
