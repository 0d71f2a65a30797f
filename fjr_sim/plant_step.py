"""One control period of the plant as a compiled Function: motor band, then RK4 with tau held.

    step(x, tau_cmd, p, motor, h) -> (x_next, tau)

x is the state (fjr_sim.state), tau_cmd the commanded torques [N·m], p the true plant's
parameters (fjr_sim.arm.param_layout), motor = [tau_stall (n), w_noload (n)], h the period [s];
tau is what the motors give: tau_cmd clipped to the torque–speed band at the rotor speeds
(paper eq. 9). The fused trial engine (fjr_controller.engine) uses the same expressions, so a
loop over this step and the engine agree bit for bit.
"""

import functools

import casadi as ca

from fjr_sim.arm import param_count, symbolic_arm
from fjr_sim.compiled import compiled
from fjr_sim.motor_band import band
from fjr_sim.state import rotor_speeds


def band_clip(arm, x, tau_cmd, motor):
    """The torque [N·m] the motors give for `tau_cmd` at the rotor speeds of state x."""
    lo, hi = band(motor, rotor_speeds(x))
    return ca.fmin(ca.fmax(tau_cmd, lo), hi)


def step_expressions(arm, x, tau_cmd, p, motor, h, substeps):
    """(x_next, tau) as expressions."""
    tau = band_clip(arm, x, tau_cmd, motor)
    return arm.rk4(x, tau, p, h, substeps), tau


@functools.lru_cache(maxsize=32)
def plant_step(chain, gravity, substeps):
    """The compiled step of the arm (chain, gravity) with `substeps` RK4 steps per period."""
    return compiled(plant_step_definition(chain, gravity, substeps))


def plant_step_definition(chain, gravity, substeps):
    """The step Function before compilation (it runs in CasADi's virtual machine)."""
    arm = symbolic_arm(chain, gravity)
    n = arm.n
    x, tau_cmd = ca.SX.sym('x', 4 * n), ca.SX.sym('tau_cmd', n)
    p, motor, h = ca.SX.sym('p', param_count(n)), ca.SX.sym('motor', 2 * n), ca.SX.sym('h')
    x_next, tau = step_expressions(arm, x, tau_cmd, p, motor, h, substeps)
    return ca.Function(f'fjr_plant_step_n{n}_s{substeps}', [x, tau_cmd, p, motor, h],
                       [x_next, tau], ['x', 'tau_cmd', 'p', 'motor', 'h'], ['x_next', 'tau'],
                       {'cse': True})


@functools.lru_cache(maxsize=16)
def rk4_step(chain, gravity):
    """The compiled unclipped RK4 step: (x, tau, p, h) -> x_next (tau held over h [s])."""
    arm = symbolic_arm(chain, gravity)
    n = arm.n
    x, tau = ca.SX.sym('x', 4 * n), ca.SX.sym('tau', n)
    p, h = ca.SX.sym('p', param_count(n)), ca.SX.sym('h')
    return compiled(ca.Function(f'fjr_rk4_n{n}', [x, tau, p, h], [arm.rk4(x, tau, p, h, 1)],
                                ['x', 'tau', 'p', 'h'], ['x_next'], {'cse': True}))
