"""Energy balance of the integrated plant: a conserved quantity and the work of the motors.

Reference: with no damping and no gravity, dE/dt = tau·θ̇ for E = ArmModel.energy (itself
checked against a sympy Lagrangian in test_dynamics). So E is constant under zero torque, and
under a torque held over each control period, E(t_{k+1}) − E(t_k) = tau_k·(θ(t_{k+1}) − θ(t_k))
exactly (the integral of tau_k·θ̇ over the period needs no quadrature). Any error in the
equations of motion that breaks the power balance (a wrong Coriolis sign, a wrong D12, a spring
on the wrong side) shows up as energy drift far above the RK4 error measured here.
"""

import math

from fjr_sim.clock import sample_time
from fjr_sim.dynamics import ArmModel
from fjr_sim.integrate import advance
from fjr_sim.state import State

DURATION = 5.0  # [s]
# Far from equilibrium: springs loaded, links and rotors moving.
X0 = State(q1=0.3, q2=1.2, th1=0.6, th2=0.8, dq1=0.5, dq2=-1.0, dth1=0.0, dth2=1.0)


def _run(config, payload, torque):
    """Energy and accumulated work at every control sample over DURATION, default integration."""
    model = ArmModel(config.robot, payload)
    period_ns = config.controller.period_ns
    period = period_ns / 1e9
    substeps = config.plant.substeps
    x = tuple(X0)
    energies, works = [model.energy(x)], [0.0]
    for k in range(round(DURATION * 1e9) // period_ns):
        tau1, tau2 = torque(sample_time(k, period_ns))
        x_next = advance(model, x, tau1, tau2, period, substeps)
        works.append(works[-1] + tau1 * (x_next[2] - x[2]) + tau2 * (x_next[3] - x[3]))
        energies.append(model.energy(x_next))
        x = x_next
    return energies, works


def test_energy_is_conserved_without_torque(paper_config):
    """Zero torque, 5 s at the default 1 ms period and substeps: |E − E0| ≤ 1e-8·E0.

    Measured: 4.8e-10 (payload 0), 6.0e-11 (payload 1 kg) relative. RK4's energy error per step is
    O((h·ω)⁵) with h·ω ≈ 0.014 for the fastest mode (K/D22 ≈ 20/0.33 rad²/s²).
    """
    for payload in (0.0, 1.0):
        energies, _ = _run(paper_config, payload, lambda t: (0.0, 0.0))
        e0 = energies[0]
        drift = max(abs(e - e0) for e in energies) / e0
        assert drift <= 1e-8, f'payload {payload}: relative energy drift {drift:.3g}'
        # The motion is not trivial: energy moves between springs and inertias.
        assert e0 > 1.0


def _torque(t):
    """A smooth, nonzero torque profile [N·m], sampled at each control sample and held."""
    return 0.4 * math.sin(2.0 * t) + 0.1, -0.3 * math.cos(3.0 * t)


def test_energy_change_equals_motor_work(paper_config):
    """E(t) − E(0) = Σ tau_k·Δθ_k at every sample over 5 s, to 1e-8·E0 [J].

    Measured: max residual 2.6e-10 J with E0 = 4.32 J and a net work of −0.20 J (|work| summed over
    the periods 0.81 J), payload 1 kg.
    """
    energies, works = _run(paper_config, 1.0, _torque)
    e0 = energies[0]
    residual = max(abs(e - e0 - w) for e, w in zip(energies, works, strict=True))
    assert residual <= 1e-8 * e0, f'energy minus work residual {residual:.3g} J'
    # The torque did work that matters at this tolerance.
    assert abs(works[-1]) > 0.05
    assert abs(energies[-1] - e0) > 0.05
