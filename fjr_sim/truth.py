"""The true plant against the controller's model: `robot` is the model, `plant_error` the truth.

A parameter p of fjr_sim.params.UNCERTAIN is (1 + plant_error.p)·robot.p in the true plant; the
link lengths, the end-effector mass and the payload's radius of gyration are known exactly.
"""

from dataclasses import replace

import numpy as np

from fjr_sim.params import UNCERTAIN, ConfigError, PlantError


def true_robot(robot, plant_error):
    """The Robot the plant simulates: `robot` with each uncertain parameter scaled by its error."""
    if plant_error.exact:
        return robot
    return replace(robot, **{name: (1.0 + getattr(plant_error, name)) * getattr(robot, name)
                             for name in UNCERTAIN})


def draw_config(config, index):
    """The Config of robust draw `index` (≥ 0): one true plant and one noise stream.

    Its relative errors are uniform in plant_error ± robust (all eight drawn, whatever their
    half-widths, so that a draw's plant does not change when another half-width does) and its
    sensing.seed is drawn after them, both from numpy's default_rng([robust.seed, index]).
    """
    if isinstance(index, bool) or not isinstance(index, int) or index < 0:
        raise ConfigError(f'draw = {index!r} must be an integer ≥ 0')
    rng = np.random.default_rng([config.robust.seed, index])
    unit = rng.uniform(-1.0, 1.0, len(UNCERTAIN))
    centre, half = config.plant_error, config.robust
    errors = {name: getattr(centre, name) + getattr(half, name) * float(u)
              for name, u in zip(UNCERTAIN, unit)}
    seed = int(rng.integers(0, 2 ** 63 - 1))
    return replace(config, plant_error=PlantError(**errors),
                   sensing=replace(config.sensing, seed=seed))
