"""DC motor torque–speed band (paper eq. 9): what torque a motor can give at a rotor speed.

u⁺ = tau_stall − (tau_stall / w_noload)·θ̇,   u⁻ = −tau_stall − (tau_stall / w_noload)·θ̇
"""

import math


def torque_band(motor, speed):
    """Available torque interval (u⁻, u⁺) [N·m] at rotor speed(s) `speed` [rad/s] (or an array)."""
    drop = motor.tau_stall / motor.w_noload * speed
    return -motor.tau_stall - drop, motor.tau_stall - drop


def apply_band(motor, tau, speed):
    """The torque [N·m] a motor commanded `tau` actually gives at `speed`: clipped to the band."""
    lo, hi = torque_band(motor, speed)
    return lo if tau < lo else hi if tau > hi else tau


def utilization(motor, tau, speed):
    """|tau| over the band limit on the side the torque acts (≤ 1: inside the band) [-].

    Infinite when the band does not reach that side at this speed (beyond the no-load speed).
    """
    lo, hi = torque_band(motor, speed)
    limit = hi if tau >= 0.0 else -lo
    if limit <= 0.0:
        return math.inf
    return abs(tau) / limit
