"""Torques replayed open loop in fjr's own plant: the band at every period, then rest at the goal.

The plant (fjr_sim.plant.Plant: the same compiled RK4 step, motor band and zero-order hold as
every trial) starts at rest at q_start with the springs at their static deflection and holds
each row of torques over one control period. The replay passes when every command lies in the
band at the rotor speed of its period (utilization ≤ 1, fjr_controller.trial's measure), and
the arm ends at rest within R_p of the goal: holding the goal's static torque g(q_end, m) for
another `hold` periods, the tip stays within R_p of the goal's tip. (With an undamped elastic
arm, "at rest" has to mean that what is left of the motion keeps the tip there.)
"""

from typing import NamedTuple

import numpy as np

from fjr_sim import robot as robots
from fjr_sim.arm import param_layout
from fjr_sim.plant import Plant


class Replay(NamedTuple):
    """What the plant did with the torques."""

    states: np.ndarray  # (N + 1 + hold) × 4n, from t = 0 [rad, rad/s]
    utilization: np.ndarray  # (N + hold) × n: |command| / the band on its side [-]
    tip_error: np.ndarray  # (N + 1 + hold): distance of the tip from the goal's [m]
    periods: int  # N, the task's control periods (the hold follows)

    @property
    def max_utilization(self):
        """The largest utilization over the task and the hold [-]."""
        return float(np.max(self.utilization))

    @property
    def end_tip_error(self):
        """The tip's distance from the goal at t = T [m]."""
        return float(self.tip_error[self.periods])

    @property
    def hold_tip_error(self):
        """The tip's largest distance from the goal from T to the end of the hold [m]."""
        return float(np.max(self.tip_error[self.periods:]))

    def end_speeds(self, n):
        """(largest |q̇|, largest |θ̇|) at t = T [rad/s]."""
        x = self.states[self.periods]
        return float(np.max(np.abs(x[2 * n:3 * n]))), float(np.max(np.abs(x[3 * n:])))

    def passes(self, r_p):
        """Band at every period, and the tip within r_p [m] of the goal from T on."""
        return self.max_utilization <= 1.0 and self.hold_tip_error <= r_p


def rest_state(config, q, payload):
    """The state at rest at q [rad] with `payload` [kg]: th = q + g(q, m)/K, no speed."""
    p = robots.parameters(config.robot, payload)
    K = p[param_layout(len(q))['K']]
    q = np.asarray(q, dtype=float)
    return np.concatenate([q, q + robots.numeric(config.robot).gravity(q, p) / K,
                           np.zeros(2 * len(q))])


def replay(config, payload, q_start, q_end, torques, hold):
    """Replay `torques` (N × n, held one period each) from rest at q_start, then hold q_end's."""
    n = len(q_start)
    p = robots.parameters(config.robot, payload)
    holding = robots.numeric(config.robot).gravity(np.asarray(q_end, dtype=float), p)
    commands = np.vstack([np.asarray(torques, dtype=float), np.tile(holding, (hold, 1))])
    plant = Plant(config.robot, config.motor, config.plant, payload,
                  config.controller.period_ns, rest_state(config, q_start, payload))
    states = [plant.state]
    for tau in commands:
        plant.step(tau)
        states.append(plant.state)
    states = np.array(states)
    motor = robots.motor_vector(config.motor, n)
    stall, no_load = motor[:n], motor[n:]
    drop = stall / no_load * states[:-1, 3 * n:]
    lo, hi = -stall - drop, stall - drop
    limit = np.where(commands >= 0.0, hi, -lo)
    with np.errstate(divide='ignore', invalid='ignore'):
        utilization = np.where(limit > 0.0, np.abs(commands) / limit, np.inf)
    numeric = robots.numeric(config.robot)
    goal = numeric.tip(np.asarray(q_end, dtype=float))
    tip_error = np.linalg.norm(numeric.tips(states[:, :n]) - goal, axis=1)
    return Replay(states, utilization, tip_error, len(torques))
