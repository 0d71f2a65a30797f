"""The torque table of an optimal path, made and replayed in fjr's own plant.

The plant (fjr_sim.plant.Plant: the compiled RK4 step, motor band and zero-order hold of every
trial) starts at rest at q_start, the springs at their static deflection, and holds each row
of torques over one control period. A row is the optimizer's period command (fjr_dlcc.flat_band:
the flat-output torque averaged over the period) plus the correction link_fl's law (poles at
CORRECTION_POLE) makes of the state the plant has reached:

    τ_k = τ̄_k + law(x_k, r_k) − law(x̂_k, r_k)        x̂_k the spline's state, r_k its jet

which is zero on the spline. It is a few 10⁻¹⁰ N·m for the paper's horizontal arm, whose open
loop is marginally stable; an arm in a vertical plane hangs at configurations gravity makes
unstable (a deviation of 10⁻⁸ rad grows to millimetres in seconds), and there it keeps the
replay on the path. The table is then fixed: replayed open loop from rest it reproduces the
same motion (the plant is deterministic; test/test_optimize.py replays it with
fjr_sim.replay, another integration). It passes when every command lies in the band at its
period's rotor speed (fjr_controller.trial's utilization ≤ 1) and the arm ends at rest within
R_p of the goal: at T the tip within R_p of the goal's, link and rotor speeds at most
REST_SPEED.
"""

from typing import NamedTuple

import numpy as np

from fjr_controller import engine
from fjr_controller.gains import resolve_gains
from fjr_sim import robot as robots
from fjr_sim.arm import param_layout
from fjr_sim.compiled import BufferedCall
from fjr_sim.controller_spec import ControllerSpec
from fjr_sim.motor_band import band
from fjr_sim.plant import Plant
from fjr_sim.state import link_angles, link_speeds, rotor_speeds

CORRECTION_POLE = -2.0  # every pole of link_fl's error dynamics in the correction [1/s]
REST_SPEED = 1e-3  # at rest: link and rotor speeds at T at most this [rad/s]


class Replay(NamedTuple):
    """The torque table and what the plant did with it."""

    commands: np.ndarray  # N × n, one row per control period from t = 0 [N·m]
    states: np.ndarray  # (N + 1) × 4n, from t = 0 [rad, rad/s]
    utilization: np.ndarray  # N × n: |command| / the band on its side [-]
    tip_error: np.ndarray  # N + 1: distance of the tip from the goal's [m]
    correction: float  # largest |τ_k − τ̄_k| [N·m]

    @property
    def max_utilization(self):
        """The largest utilization over the task [-]."""
        return float(np.max(self.utilization))

    @property
    def end_tip_error(self):
        """The tip's distance from the goal at t = T [m]."""
        return float(self.tip_error[-1])

    def end_speeds(self):
        """(largest |q̇|, largest |θ̇|) at t = T [rad/s]."""
        x = self.states[-1]
        return float(np.max(np.abs(link_speeds(x)))), float(np.max(np.abs(rotor_speeds(x))))

    def in_band(self):
        """Every command within the band at its period's rotor speed."""
        return self.max_utilization <= 1.0

    def at_rest(self, r_p):
        """At T the tip within r_p [m] of the goal, link and rotor speeds at most REST_SPEED."""
        return self.end_tip_error <= r_p and max(self.end_speeds()) <= REST_SPEED

    def passes(self, r_p):
        """Band at every period, and at T the tip within r_p [m] of the goal, at rest."""
        return self.in_band() and self.at_rest(r_p)


def rest_state(config, q, payload):
    """The state at rest at q [rad] with `payload` [kg]: th = q + g(q, m)/K, no speed."""
    p = robots.parameters(config.robot, payload)
    q = np.asarray(q, dtype=float)
    K = p[param_layout(len(q))['K']]
    return np.concatenate([q, q + robots.numeric(config.robot).gravity(q, p) / K,
                           np.zeros(2 * len(q))])


def correction_law(config):
    """(law, gains): link_fl's compiled law for the arm and its gains at CORRECTION_POLE."""
    chain = robots.robot_chain(config.robot)
    spec = ControllerSpec(method='link_fl', poles=(CORRECTION_POLE,),
                          rate_hz=config.controller.rate_hz)
    law = BufferedCall(engine.law_function(chain, config.robot.gravity, 'link_fl'))
    return law, np.asarray(resolve_gains(spec), dtype=float)


def make_and_replay(config, payload, q_start, q_end, feedforward, plan, references):
    """The torque table from the period commands `feedforward` (N × n) along the spline.

    `plan` ((N + 1) × 4n) is the spline's state and `references` ((N + 1) × 5n) its jet
    [q, q̇, q̈, q⃛, q⁗] at the samples.
    """
    feedforward = np.asarray(feedforward, dtype=float)
    count, n = feedforward.shape
    law, gains = correction_law(config)
    pm = robots.parameters(config.robot, payload)
    plant = Plant(config.robot, config.motor, config.plant, payload,
                  config.controller.period_ns, rest_state(config, q_start, payload))
    states, commands = [plant.state], np.empty((count, n))
    for k in range(count):
        r = references[k]
        reached = law(plant.state, r, pm, gains)[0].copy()  # the call's buffer is reused
        correction = reached - law(plan[k], r, pm, gains)[0]
        commands[k] = feedforward[k] + correction
        plant.step(commands[k])
        states.append(plant.state)
    return evaluate(config, q_end, commands, np.array(states),
                    float(np.max(np.abs(commands - feedforward))))


def evaluate(config, q_end, commands, states, correction):
    """The Replay of `commands` (N × n) and the states they led to ((N + 1) × 4n).

    `correction` is the largest |τ_k − τ̄_k| [N·m] the table carries.
    """
    lo, hi = band(robots.motor_vector(config.motor, commands.shape[1]),
                  rotor_speeds(states[:-1]))
    limit = np.where(commands >= 0.0, hi, -lo)
    with np.errstate(divide='ignore', invalid='ignore'):
        utilization = np.where(limit > 0.0, np.abs(commands) / limit, np.inf)
    numeric = robots.numeric(config.robot)
    goal = numeric.tip(np.asarray(q_end, dtype=float))
    tip_error = np.linalg.norm(numeric.tips(link_angles(states)) - goal, axis=1)
    return Replay(commands, states, utilization, tip_error, correction)
