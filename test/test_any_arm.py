"""Trials and studies of arms other than the paper's: URDF presets, gravity, joint paths.

References: an independent sympy Lagrangian integrated by numpy RK4 (test/reference/
sympy_planar.py) for a replay from torques; the reference loop (fjr_controller.trial.simulate)
for the compiled engine, bit for bit; CasADi's virtual machine for the compiled C, bit for bit;
and config/paper.yaml's study for the same arm written as a URDF.
"""

from dataclasses import replace

import casadi as ca
from conftest import REPO
import numpy as np
import pytest
from reference.presets import make_urdfs
from reference.sympy_planar import PlanarLinks, planar_model, replay

from fjr_controller import engine
from fjr_controller.trial import evaluate_samples, setup_trial, simulate, simulate_fast
from fjr_dlcc.parallel import executor
from fjr_dlcc.study import method_config, run_and_report, run_study
from fjr_sim import compiled
from fjr_sim.params import PlantError, Sensing, load_config

PLANAR3 = REPO / 'config' / 'planar3_vertical.yaml'
METHODS = ('link_fl', 'rotor_fl', 'joint_fl', 'feedforward')


def planar3(method='link_fl', **changes):
    config = method_config(load_config(PLANAR3), method)
    return replace(config, **changes) if changes else config


def test_replay_against_a_sympy_lagrangian():
    """A link_fl trial's applied torques replayed on a sympy model give the trial's states.

    The torques are held over each period and integrated by numpy RK4 on the Lagrangian of the
    same arm (no URDF); 1e-9 rad, rad/s: an open loop over 5000 steps lets rounding grow (the
    worst seen is 1e-10).
    """
    config = planar3()
    setup = setup_trial(config, 0.4)
    states, commands, reason, _ = simulate_fast(setup)
    assert not reason
    trial = evaluate_samples(setup, states, commands)
    table = make_urdfs().PLANAR3
    lengths, masses = table['lengths'], table['masses']
    model = planar_model(PlanarLinks(
        tuple(lengths), tuple(masses), tuple(length / 2.0 for length in lengths),
        tuple(m * length ** 2 / 12.0 for m, length in zip(masses, lengths)), 9.81))
    robot = config.robot
    replayed = replay(model, states[0], trial.tau[:-1], setup.period_ns / 1e9, robot.K, robot.Jr,
                      0.4, 0.0)
    assert np.max(np.abs(replayed - states)) < 1e-9


def test_link_fl_tracks_the_joint_path_of_a_vertical_arm():
    """With an exact model link_fl keeps the tip within 0.5 µm of the desired joint path's.

    Payload known, exact sensing; 0.13 µm seen at poles −20 s⁻¹, 1 kHz (the zero-order hold's
    error, first order in the period).
    """
    setup = setup_trial(planar3(), 0.0)
    trial = evaluate_samples(setup, *simulate_fast(setup)[:3])
    assert trial.complete
    assert np.max(trial.tip_error) < 0.5e-6
    n = setup.chain.n
    assert np.max(np.abs(trial.state[:, :n] - setup.reference.R[:n].T)) < 2e-6


NOISY = Sensing(delay_steps=2, position_noise=1e-5, velocity_noise=1e-4,
                encoder_resolution=1e-5, seed=4)


@pytest.mark.parametrize('method', METHODS)
@pytest.mark.parametrize('sensing', (Sensing(), NOISY), ids=('exact', 'noisy'))
def test_engine_is_the_reference_loop(method, sensing):
    """The compiled engine and the plain loop give the same samples, bit for bit.

    On the 3-joint arm with gravity, a true plant that is not the model, and delayed, noisy,
    quantized sensing.
    """
    config = planar3(method, sensing=sensing,
                     plant_error=PlantError(K=(0.05, -0.05, 0.02), Jr=0.03, mass=(0.1, 0.0, -0.1)))
    config = replace(config, path=replace(config.path, duration=1.5))
    setup = setup_trial(config, 0.6)
    loop, fast = simulate(setup), simulate_fast(setup)
    assert loop.reason == fast.reason
    for a, b in zip(loop[:2] + loop[3:], fast[:2] + fast[3:]):
        assert np.array_equal(a, b, equal_nan=True)


def test_engine_stops_where_the_loop_stops():
    """A trial that runs away ends at the same sample with the same reason both ways."""
    config = planar3('feedforward')
    config = replace(config, plant=replace(config.plant, runaway_angle=1.55))
    setup = setup_trial(config, 2.0)
    loop, fast = simulate(setup), simulate_fast(setup)
    assert loop.reason and loop.reason == fast.reason
    assert len(loop.states) == len(fast.states) < setup.steps + 1
    assert np.array_equal(loop.commands, fast.commands, equal_nan=True)


def test_compiled_code_is_the_virtual_machine():
    """The gcc-compiled chunk Function and CasADi's virtual machine agree bit for bit."""
    setup = setup_trial(planar3(), 0.3)
    key = (setup.chain, setup.config.robot.gravity, 'link_fl', 1, 0, False, False)
    vm = engine.chunk_definition(*key)
    built = engine.chunk_function(*key)
    assert built.name() == vm.name()
    args = [np.asarray(setup.x0), setup.reference.R[:, :engine.CHUNK],
            np.zeros((0, engine.CHUNK)), setup.pp, setup.pm, np.asarray(setup.gains),
            setup.motor, 1e-3, np.zeros(0)]
    for a, b in zip(built(*args), vm(*args)):
        assert np.array_equal(np.asarray(a), np.asarray(b))


def test_compiled_libraries_are_cached(tmp_path, monkeypatch):
    """A second build of the same Function loads the cached library (no new file)."""
    monkeypatch.setenv(compiled.CACHE_ENV, str(tmp_path))
    x = ca.SX.sym('x', 2)
    f = ca.Function('fjr_test_cache', [x], [ca.sin(x) * 2.0])
    first = compiled.compiled(f)
    files = sorted(tmp_path.iterdir())
    second = compiled.compiled(f)
    assert sorted(tmp_path.iterdir()) == files  # the library and its sha256
    assert [p.suffix for p in files] == ['.so', '.sha256']
    assert np.array_equal(np.asarray(first([0.3, 1.0])), np.asarray(second([0.3, 1.0])))


def test_paper_study_from_its_urdf(paper_config):
    """The paper's study from config/paper_urdf.yaml gives config/paper.yaml's DLCC figures."""
    urdf = load_config(REPO / 'config' / 'paper_urdf.yaml')
    a = {r.method: r.search.dlcc for r in run_study(paper_config)[0]}
    b = {r.method: r.search.dlcc for r in run_study(urdf)[0]}
    assert a == b == {'link_fl': 1.73046875, 'rotor_fl': 1.73046875, 'joint_fl': 1.484375,
                      'feedforward': 0.6796875}


def test_without_a_compiler_functions_run_in_the_virtual_machine(monkeypatch, caplog):
    """No C compiler: compiled() hands back the Function itself and warns once."""
    monkeypatch.setattr(compiled, 'compiler', lambda: None)
    monkeypatch.setattr(compiled, '_warned', set())
    x = ca.SX.sym('x')
    f = ca.Function('fjr_test_vm', [x], [2.0 * x])
    assert compiled.compiled(f) is f
    assert compiled.compiled(f) is f
    assert caplog.text.count('no C compiler') == 1


def test_a_robust_study_of_a_urdf_arm_resumes_and_runs_on_workers(tmp_path):
    """Robust draws (per-link mass errors, noisy sensing), resume and Dask work for a URDF arm.

    Reference: the same study run serially into a fresh folder; a rerun into that folder finds
    every trial and draw and gives the same summary; two Dask workers give it too (exact).
    """
    config = planar3(sensing=NOISY)
    config = replace(config, path=replace(config.path, duration=0.5),
                     robust=replace(config.robust, draws=2, K=0.05, mass=0.1),
                     study=replace(config.study, methods=('link_fl',), max_payload=1.0))
    first = run_and_report(config, tmp_path / 'a', show_progress=False)
    draws = first['controllers']['link_fl']['robust']['draws']
    assert len(draws) == 2 and len(draws[0]['plant_error']['mass']) == 3
    assert run_and_report(config, tmp_path / 'a', show_progress=False) == first
    cluster = executor(workers=2)
    try:
        on_workers = run_and_report(config, tmp_path / 'b', show_progress=False,
                                    executor=cluster)
    finally:
        cluster.close()
    assert on_workers['controllers'] == first['controllers']
