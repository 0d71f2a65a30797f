"""The control laws, one module each, registered by name in one place (METHODS, below).

A law maps what the controller sees to rotor torques, as CasADi expressions over the
controller's model (fjr_sim.arm.SymbolicArm), so the trial engine compiles it with the plant:

    torque(arm, m, r, pm, gains) -> tau (n)
        m      measured state (fjr_sim.state layout, 4n)
        r      reference jet [q_d, q̇_d, q̈_d, q⃛_d, q⁗_d] (5n)
        pm     the controller's model parameters (fjr_sim.arm.param_layout)
        gains  ascending gains k0 … k_{r−1}, r = relative_degree (fjr_controller.gains)
    design_state(arm, r0, pm) -> (th, θ̇) the springs the law's own model predicts at t = 0

Each module defines NAME (its own module name), RELATIVE_DEGREE, torque and design_state. The
registry holds the module of each name in fjr_sim.controller_spec.METHODS, the choices of
`controller.method` (kept with the configuration's schema, so that the configuration never
imports a law), in the study's default order: adding a law is its module here, its name there,
and its tests.
"""

from collections.abc import Callable
from dataclasses import dataclass
from importlib import import_module

from fjr_sim.controller_spec import METHODS


@dataclass(frozen=True)
class Law:
    """One control law: its name, relative degree (0: open loop) and expressions."""

    name: str
    relative_degree: int
    torque: Callable
    design_state: Callable
    summary: str


def _registered(name):
    """The Law of module fjr_controller.laws.<name>."""
    module = import_module(f'{__name__}.{name}')
    return Law(module.NAME, module.RELATIVE_DEGREE, module.torque, module.design_state,
               module.__doc__.strip().splitlines()[0])


LAWS = {name: _registered(name) for name in METHODS}


def law(method):
    """The registered Law `method`; ValueError naming the known ones otherwise."""
    try:
        return LAWS[method]
    except KeyError:
        raise ValueError(f'unknown controller.method {method!r}; known: '
                         f'{", ".join(LAWS)}') from None
