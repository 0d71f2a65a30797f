"""controller.predict_steps: the law acts on the state its model predicts, under what it sent.

References: the engine against the reference loop, bit for bit (the loop steps the model with
fjr_sim.plant_step, the engine fuses the same expressions); and, with the exact model (the true
plant is the controller's model), a trial whose measurements are d periods late and whose law
predicts d periods on against the trial without delay: the same states bit for bit, since the
prediction is then exactly the true state.
"""

from dataclasses import replace

import numpy as np
import pytest

from fjr_controller.trial import setup_trial, simulate, simulate_fast
from fjr_sim.params import ConfigError


def delayed(config, delay, predict):
    """`config` with sensing.delay_steps = delay and controller.predict_steps = predict."""
    return replace(config, sensing=replace(config.sensing, delay_steps=delay),
                   controller=replace(config.controller, predict_steps=predict))


@pytest.mark.parametrize(('delay', 'predict'), [(1, 1), (2, 1), (0, 2)])
def test_the_engine_predicts_as_the_reference_loop(paper_config, delay, predict):
    setup = setup_trial(delayed(paper_config, delay, predict), 1.0)
    loop, fast = simulate(setup), simulate_fast(setup)
    assert np.array_equal(loop.states, fast.states)
    assert np.array_equal(loop.commands, fast.commands) and loop.reason == fast.reason


@pytest.mark.parametrize('delay', [1, 2])
def test_predicting_the_delay_with_the_exact_model_undoes_it(paper_config, delay):
    reference = simulate_fast(setup_trial(paper_config, 1.0))
    late = simulate_fast(setup_trial(delayed(paper_config, delay, 0), 1.0))
    predicted = simulate_fast(setup_trial(delayed(paper_config, delay, delay), 1.0))
    assert np.array_equal(predicted.states, reference.states)
    assert not np.array_equal(late.states, reference.states)  # the delay does change it


@pytest.mark.parametrize('value', [-1, 101, 1.5])
def test_predict_steps_is_refused_outside_its_range(paper_config, value):
    with pytest.raises(ConfigError, match=r'controller\.predict_steps'):
        replace(paper_config.controller, predict_steps=value)
