"""The true plant against the controller's model: `robot` is the model, `plant_error` the truth.

A parameter of fjr_sim.params.UNCERTAIN is (1 + plant_error.p) times the model's in the true
plant (fjr_sim.robot.parameters); the kinematics, the end-effector mass and the payload body
(robot.payload_com and robot.payload_gyration, fjr_sim.payload) are known exactly: every
draw carries the same body, the mass its search tries.
"""

from dataclasses import replace

import numpy as np

from fjr_sim.params import PER_LINK, UNCERTAIN, ConfigError, PlantError, joint_values
from fjr_sim.robot import joint_count


def draw_config(config, index):
    """The Config of robust draw `index` (≥ 0): one true plant and one noise stream.

    From numpy's default_rng([robust.seed, index]), uniform in (−1, 1): one value for K and one
    for Jr (every joint), then one per link for the mass, the centre of mass and the inertia,
    each scaled by its robust half-width around plant_error. All are drawn, whatever their
    half-widths, so that a draw's plant does not change when another half-width does; the
    sensing seed is drawn after them.
    """
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise ConfigError(f'draw = {index!r} must be an integer ≥ 0')
    n = joint_count(config.robot)
    rng = np.random.default_rng([config.robust.seed, index])
    counts = [n if name in PER_LINK else 1 for name in UNCERTAIN]
    unit = rng.uniform(-1.0, 1.0, sum(counts))
    centre, half = config.plant_error, config.robust
    errors, start = {}, 0
    for name, count in zip(UNCERTAIN, counts):
        draws = unit[start:start + count].tolist() * (n // count)
        start += count
        errors[name] = tuple(c + getattr(half, name) * u for c, u in zip(
            joint_values(f'plant_error.{name}', getattr(centre, name), n), draws))
    seed = int(rng.integers(0, 2 ** 63 - 1))
    return replace(config, plant_error=PlantError(**errors),
                   sensing=replace(config.sensing, seed=seed))
