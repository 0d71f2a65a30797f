"""The DC motors' torque–speed band (paper eq. 9), on numpy arrays and CasADi expressions alike.

At rotor speed θ̇ a motor of stall torque τs and no-load speed ω0 gives any torque in

    [−τs − (τs/ω0)·θ̇,  τs − (τs/ω0)·θ̇]

`motor` is the vector [τs (n), ω0 (n)] of fjr_sim.robot.motor_vector.
"""


def band(motor, dth):
    """(lowest, highest) torque [N·m] the motors give at rotor speeds `dth` [rad/s]."""
    n = motor.shape[0] // 2
    stall, no_load = motor[:n], motor[n:]
    drop = stall / no_load * dth
    return -stall - drop, stall - drop
