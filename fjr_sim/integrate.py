"""Advance the plant over one control period with the torque held (zero-order hold), by RK4.

Within a period the torque is constant, so the right-hand side is smooth and classical RK4 with a
fixed number of substeps is deterministic and 4th-order accurate; test_integrate measures the
step-halving error against everything the DLCC depends on.
"""


def rk4_step(model, x, tau1, tau2, h):
    """One classical Runge–Kutta step of `h` [s] from state tuple `x`; returns a tuple."""
    f = model.derivative
    half = 0.5 * h
    k1 = f(x, tau1, tau2)
    k2 = f(tuple(xi + half * ki for xi, ki in zip(x, k1)), tau1, tau2)
    k3 = f(tuple(xi + half * ki for xi, ki in zip(x, k2)), tau1, tau2)
    k4 = f(tuple(xi + h * ki for xi, ki in zip(x, k3)), tau1, tau2)
    sixth = h / 6.0
    return tuple(xi + sixth * (a + 2.0 * (b + c) + d)
                 for xi, a, b, c, d in zip(x, k1, k2, k3, k4))


def advance(model, x, tau1, tau2, period, substeps=1):
    """State after `period` [s] under torques held at (tau1, tau2) [N·m], `substeps` RK4 steps."""
    h = period / substeps
    for _ in range(substeps):
        x = rk4_step(model, x, tau1, tau2, h)
    return x
