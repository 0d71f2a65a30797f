"""Trade-off studies: the time-scaled path, the pole optimizer and the shortest duration.

References: the path polynomials evaluated here (x(t·T0/T)); separate study_method searches and
trials (the same deterministic computations: exact equality); scipy's bounded minimizer is
checked only through what it returns against those separate searches.
"""

from dataclasses import replace
import json

import numpy as np
import pytest

from fjr_controller.trial import run_trial
from fjr_controller.verdict import evaluate
from fjr_dlcc import study, tradeoffs
from fjr_sim.params import ConfigError
from fjr_sim.reference import desired_path


def unknown_payload(config, methods=('link_fl',)):
    """The model carries no payload; a coarse search (0.05 kg) of `methods`."""
    return replace(config,
                   controller=replace(config.controller, model_knows_payload=False,
                                      model_payload=0.0),
                   study=replace(config.study, methods=methods, tolerance=0.05,
                                 payload_step=0.5, probe_steps=0))


@pytest.mark.parametrize('duration', [3.0, 6.5, 10.0])
def test_a_scaled_path_is_the_same_path_in_another_time(paper_config, duration):
    """tip_T(t) = tip_T0(t·T0/T) at 50 times (polynomials evaluated with numpy), T set."""
    scaled = tradeoffs.with_duration(paper_config, duration)
    assert scaled.path.duration == duration
    new = desired_path(scaled.path, scaled.robot)
    for t in np.linspace(0.0, duration, 50):
        s = t * paper_config.path.duration / duration
        x = np.polynomial.polynomial.polyval(s, paper_config.path.x)
        y = np.polynomial.polynomial.polyval(s, paper_config.path.y)
        assert np.allclose(new.tip(t), (x, y, 0.0), rtol=0.0, atol=1e-14)


def test_pole_sweep_shows_accuracy_then_actuator_binding(paper_config, tmp_path):
    """link_fl not knowing the payload: accuracy binds at −5 s⁻¹, the actuator at −20 s⁻¹.

    At −5 the tip error at the DLCC is near R_p; at −20 the utilization is near 1 and the tip
    error well below R_p.

    Reference: separate study_method searches at each pole (exact equality of the entries).
    """
    config = unknown_payload(paper_config)
    sweep = tradeoffs.run_pole_sweep(config, [-5.0, -20.0], tmp_path, show_progress=False)
    assert json.loads((tmp_path / 'sweep.json').read_text()) == sweep
    slow, fast = sweep['studies']['-5']['link_fl'], sweep['studies']['-20']['link_fl']
    assert slow['binding'] == 'accuracy' and fast['binding'] == 'actuator'
    r_p = config.study.r_p
    assert 0.9 * r_p < slow['max_tip_error_at_dlcc_m'] <= r_p
    assert fast['max_tip_error_at_dlcc_m'] < 0.2 * r_p
    assert 0.95 < fast['max_utilization_at_dlcc'] <= 1.0
    for pole, entry in ((-5.0, slow), (-20.0, fast)):
        separate = study.study_method(tradeoffs.with_pole(config, pole), 'link_fl')
        assert entry == tradeoffs.point_entry(separate)
    assert '## At the DLCC' in (tmp_path / 'sweep.md').read_text()


def test_optimal_pole_beats_every_pole_evaluated_and_the_default(paper_config, tmp_path):
    """The optimum's DLCC is the largest of the poles evaluated, at least the default pole's.

    Each pole evaluated is a real search; the optimum lies in the bounds.

    Reference: a separate search at the optimum and at the default pole −10 s⁻¹.
    """
    config = unknown_payload(replace(paper_config, path=replace(paper_config.path,
                                                                duration=2.5)))
    optimal = tradeoffs.run_optimal_poles(config, (-20.0, -5.0), tmp_path, show_progress=False)
    m = optimal['methods']['link_fl']
    assert -20.0 <= m['optimal_pole'] <= -5.0
    assert m['dlcc_kg'] == max(e['search_dlcc_kg'] for e in m['evaluated'])
    separate = study.study_method(tradeoffs.with_pole(config, m['optimal_pole']), 'link_fl')
    assert separate.search.dlcc == m['dlcc_kg']
    default = study.study_method(tradeoffs.with_pole(config, -10.0), 'link_fl')
    assert m['at_default']['search_dlcc_kg'] == default.search.dlcc <= m['dlcc_kg']
    assert (tmp_path / 'optimal_poles.png').read_bytes()[:4] == b'\x89PNG'
    assert f"{m['optimal_pole']:.3f}" in (tmp_path / 'optimal_poles.md').read_text()


@pytest.mark.parametrize('bounds', [(-2.0, -40.0), (-5.0, 0.0), (-5.0, 3.0)])
def test_bad_pole_bounds_are_refused(paper_config, tmp_path, bounds):
    """Bounds must be two negative poles, lower first."""
    with pytest.raises(ConfigError, match='the range must be two poles'):
        tradeoffs.run_optimal_poles(paper_config, bounds, tmp_path, show_progress=False)


def test_shortest_duration_carries_the_payload_and_a_shorter_one_does_not(paper_config,
                                                                          tmp_path):
    """rotor_fl, 0.4 kg, not knowing it: at T* it passes, at T* − 0.01 s it fails.

    Reference: trials run here on the time-scaled path.
    """
    config = unknown_payload(paper_config, methods=('rotor_fl',))
    sweep = tradeoffs.run_duration_sweep(config, [4.0, 5.0], tmp_path, carry=0.4,
                                         show_progress=False)
    shortest = sweep['shortest']['rotor_fl']['duration_s']
    assert 4.0 < shortest <= 5.0
    cfg = replace(config, controller=replace(config.controller, method='rotor_fl'))
    r_p = config.study.r_p
    assert evaluate(run_trial(tradeoffs.with_duration(cfg, shortest), 0.4), r_p).passed
    assert not evaluate(run_trial(tradeoffs.with_duration(cfg, shortest - 0.01), 0.4),
                        r_p).passed
    assert sweep['studies']['5']['rotor_fl']['search_dlcc_kg'] >= 0.4
    assert 'Shortest duration that carries 0.4 kg' in (tmp_path / 'duration.md').read_text()


@pytest.mark.parametrize('durations', [[5.0, 4.0], [0.0, 3.0], [3.0, 3.0]])
def test_bad_durations_are_refused(paper_config, tmp_path, durations):
    """Durations must be positive and increasing."""
    with pytest.raises(ConfigError, match='positive durations'):
        tradeoffs.run_duration_sweep(paper_config, durations, tmp_path, show_progress=False)
