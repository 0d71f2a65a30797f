"""The pure pieces of a run on a real arm, each against an independent reference.

The plan, the hold, the follower, timing, the guided search, the emulated arm's clock and the
evaluation from stamps.

References: the plan's segments against their boundary conditions (the jets they must match,
exactly up to rounding, 1e-9) and against finite differences of themselves (1e-5 relative);
the plan's and the follower's torques against fjr_controller.trial's law and the motor band
formula of eq. 9 written out here; the emulated arm against fjr_sim.plant.Plant stepped by hand
with the same commands (bit for bit); timing percentiles against numpy on the same values; the
guided search against fjr_dlcc.search on the same feasibility function; evaluate_stamped at the
control samples against evaluate_samples (bit for bit).
"""

import math

from conftest import PAPER_YAML, REPO
import numpy as np
import pytest

from fjr_controller.follower import Follower, LawRefusedError
from fjr_controller.plan import ORDER, Plan, Segment, Stop, utilization
from fjr_controller.timing import Timing
from fjr_controller.trial import evaluate_samples, evaluate_stamped, setup_trial, simulate_fast
from fjr_dlcc.guided_search import GuidedSearch
from fjr_dlcc.hardware_run import capture_fault, timing_fault
from fjr_dlcc.search import search
from fjr_sim.free_run import MAX_BURST, FellBehindError, FreeRun
from fjr_sim.histogram import BIN_NS, BLOCK, LONGEST_NS, Histogram
from fjr_sim.params import ConfigError, load_config
from fjr_sim.plant import Plant
from fjr_sim.realtime import DutyCap

REST_TO_REST = REPO / 'config' / 'paper_rest_to_rest.yaml'


@pytest.fixture(scope='module')
def rest_to_rest():
    """The paper's arm on its rest-to-rest 8 s path (the hardware flow's task)."""
    return load_config(PAPER_YAML, REST_TO_REST)


def test_the_rest_to_rest_path_starts_and_ends_at_rest(rest_to_rest, paper_config):
    """Reference: the overlay's polynomial; its ends are the paper path's ends, at rest."""
    setup = setup_trial(rest_to_rest, 0.0)
    paper = setup_trial(paper_config, 0.0).reference.R
    R = setup.reference.R
    n = 2
    assert np.allclose(R[:n, 0], paper[:n, 0], atol=1e-12)
    assert np.allclose(R[:n, -1], paper[:n, -1], atol=1e-9)
    assert np.allclose(R[n:, 0], 0.0, atol=1e-15) and np.allclose(R[n:, -1], 0.0, atol=1e-9)


def test_a_segment_matches_both_jets_and_is_its_own_derivative():
    """The degree-9 polynomial hits both 5 × n jets; its derivatives by finite differences."""
    rng = np.random.default_rng(3)
    start, end = rng.normal(size=(5, 2)), rng.normal(size=(5, 2))
    segment = Segment(start, end, 2.5)
    assert np.allclose(segment.jet(0.0), start, atol=1e-9)
    assert np.allclose(segment.jet(2.5), end, atol=1e-9)
    h, s = 1e-6, 1.1
    for k in range(ORDER):
        numeric = (segment.jet(s + h)[k] - segment.jet(s - h)[k]) / (2 * h)
        assert np.allclose(numeric, segment.jet(s)[k + 1], rtol=1e-5, atol=1e-5)
    times = np.linspace(0.0, 2.5, 9)
    assert np.allclose(segment.jets(times), [segment.jet(t) for t in times], atol=1e-12)


def test_the_plan_joins_its_segments_smoothly_and_keeps_to_the_band(rest_to_rest):
    """C⁴ at both junctions; the approach and stop within MARGIN (or the band) everywhere."""
    setup = setup_trial(rest_to_rest, 1.0)
    q0 = setup.reference.R[:2, 0] + np.array([0.1, -0.1])
    plan = Plan(rest_to_rest, 1.0, q0)
    for tau in (plan.Ta, plan.Ta + plan.T):
        assert np.allclose(plan.column(tau - 1e-9), plan.column(tau + 1e-9), atol=1e-6)
    assert np.allclose(plan.column(0.0)[:2], q0) and np.allclose(plan.column(0.0)[2:], 0.0)
    after = plan.column(plan.duration + 1.0)
    assert np.allclose(after[2:], 0.0)
    jets = plan.approach.jets(np.linspace(0.0, plan.Ta, 200))
    assert utilization(rest_to_rest.robot, rest_to_rest.motor, 1.0, jets) <= 0.8 + 1e-12
    same = Plan(rest_to_rest, 1.0, q0, (plan.Ta, plan.Ts))
    assert np.array_equal(same.column(1.234), plan.column(1.234))


def test_the_utilization_is_eq_9_of_the_flexible_inverse_dynamics(rest_to_rest):
    """Reference: τ = Jr·θ̈ + K·(θ − q) along the path, written out with the trial's reference."""
    setup = setup_trial(rest_to_rest, 1.0)
    R = setup.reference.R[:, ::400].T.reshape(-1, 5, 2)
    from fjr_sim import robot as robots

    numeric = robots.numeric(rest_to_rest.robot)
    p = setup.pp
    worst = 0.0
    for jet in R:
        s, ds, dds = numeric.inverse_dynamics_jet(*jet, p)
        th, dth, ddth = jet[0] + s / 20.0, jet[1] + ds / 20.0, jet[2] + dds / 20.0
        tau = 3.0 * ddth + 20.0 * (th - jet[0])
        for i in range(2):
            top = 0.424 - 0.424 / 1.0 * dth[i]
            bottom = -0.424 - 0.424 / 1.0 * dth[i]
            worst = max(worst, tau[i] / top if tau[i] >= 0 else tau[i] / bottom)
    assert utilization(rest_to_rest.robot, rest_to_rest.motor, 1.0, R) == pytest.approx(
        worst, rel=1e-12)


def test_a_hold_at_rest_stays_and_one_from_motion_comes_to_rest(paper_config):
    """Stop: at rest it holds the pose exactly; from mid-path motion the arm stops.

    Reference: the plant (fjr_sim.plant) under link_fl following Stop with one period of
    actuation delay, as on a real arm; at rest after the stop to 1e-9 rad/s.
    """
    x = np.array((0.2, 1.2, 0.2, 1.2, 0.0, 0.0, 0.0, 0.0))
    stop = Stop(paper_config, 0.0, x)
    assert np.allclose(stop.column(0.0)[:2], x[:2]) and np.allclose(stop.column(9.0)[:2], x[:2])
    setup = setup_trial(paper_config, 0.5)
    moving = tuple(simulate_fast(setup).states[2500])
    follower = Follower(setup_trial(paper_config, 0.5), 'hold', hardware=True)
    plant = Plant(paper_config.robot, paper_config.motor, paper_config.plant, 0.5,
                  setup.period_ns, moving)
    held = (0.0, 0.0)
    for k in range(8000):
        answer = follower.answer(k * setup.period_ns, plant.state)
        plant.step(held)
        held = answer.command
    assert max(abs(v) for v in plant.state[4:]) < 1e-9


def test_a_hold_from_a_state_before_the_reset_builds_nothing_in_the_loop(paper_config,
                                                                          monkeypatch):
    """hold_from=(stamp, x): the Stop of x timed from stamp, built when the Follower is.

    Reference: the hold that builds its Stop at its first state, given that state (x at the
    stamp), bit for bit at the next state; with Stop made to fail after construction, the
    follower still answers. In the simulation (not hardware) hold_from is not used: its stamps
    restart with every trial.
    """
    import fjr_controller.follower as follower_module

    setup = setup_trial(paper_config, 0.5)
    states = simulate_fast(setup).states
    stamp, x, y = 7_000_000, tuple(states[2500]), tuple(states[2501])
    at_first = Follower(setup_trial(paper_config, 0.5), 'hold', hardware=True)
    at_first.answer(stamp, x)
    before = Follower(setup_trial(paper_config, 0.5), 'hold', hardware=True,
                      hold_from=(stamp, x))
    monkeypatch.setattr(follower_module, 'Stop', None)  # a Stop built now would fail
    assert before.answer(stamp + setup.period_ns, y) == at_first.answer(
        stamp + setup.period_ns, y)
    assert Follower(setup, 'hold', hold_from=(stamp, x)).t0 is None


def test_the_follower_clamps_to_the_band_on_a_real_arm_only(paper_config):
    """Hardware: the command is the law's clamped by eq. 9 at the measured rotor speed."""
    setup = setup_trial(paper_config, 0.0)
    x = (*setup.x0[:4], 0.0, 0.0, 0.5, -0.5)  # rotor speeds ±0.5 rad/s
    law = setup_trial(paper_config, 0.0).law.torque(0.0, x)
    plain = Follower(setup_trial(paper_config, 0.0), 'path').answer(0, x)
    assert plain.command == plain.law == law and not plain.clamped
    hardware = Follower(setup_trial(paper_config, 0.0), 'path', hardware=True).answer(0, x)
    lo = [-0.424 - 0.424 * 0.5, -0.424 + 0.424 * 0.5]
    hi = [0.424 - 0.424 * 0.5, 0.424 + 0.424 * 0.5]
    expected = tuple(min(max(t, a), b) for t, a, b in zip(law, lo, hi))
    assert hardware.law == law and hardware.command == expected
    assert hardware.clamped == (expected != law)


@pytest.mark.parametrize(('kind', 'options', 'message'), [
    ('pursue', {}, "reference = 'pursue' is not one of"),
    ('plan', {}, 'reference = plan needs plan_start'),
    ('hold', {'hold_pose': (0.1,)}, 'hold_pose needs 2 finite values'),
    ('plan', {'plan_start': (0.1, math.nan)}, 'plan_start needs 2 finite values'),
    ('plan', {'plan_start': (0.1, 0.2), 'plan_durations': (1.0, 0.0)},
     'plan_durations must be positive'),
])
def test_bad_follower_settings_are_refused_naming_them(paper_config, kind, options, message):
    with pytest.raises(ConfigError, match=message):
        Follower(setup_trial(paper_config, 0.0), kind, **options)


def test_a_law_that_gives_no_torque_is_a_refusal(paper_config):
    setup = setup_trial(paper_config, 0.0)
    with pytest.raises(LawRefusedError, match='not finite'):
        Follower(setup, 'path').answer(0, (math.nan,) * 8)


def test_the_emulated_arm_is_the_plant_stepped_with_the_commands_held(paper_config):
    """FreeRun: every due period one Plant step with the last command; stamps on the grid.

    Reference: a Plant stepped by hand with the same commands, bit for bit; before the first
    command the holding torque; zero torque once states went out unanswered for the timeout
    (counted from when they went out, not from their stamps: a burst is nobody's to answer),
    from the first period that begins the timeout after, even within a burst.
    """
    c = paper_config
    x0 = (0.2, 1.2, 0.2, 1.2, 0.0, 0.0, 0.0, 0.0)
    period = c.controller.period_ns

    def plant():
        return Plant(c.robot, c.motor, c.plant, 0.0, period, x0)

    run = FreeRun(plant(), period, 1_000, (0.01, -0.01), timeout_ns=5 * period)
    reference = plant()
    samples = run.advance(1_000 + 3 * period + 17)  # the start and three periods
    assert [s.stamp_ns for s in samples] == [1_000 + k * period for k in range(4)]
    for _ in range(3):
        reference.step((0.01, -0.01))
    assert samples[-1].state == reference.state

    def out(now_ns):  # the states due by now_ns, sent at now_ns
        samples = run.advance(now_ns)
        for sample in samples:
            run.sent(sample, now_ns)
        return samples

    run.command((0.1, 0.2))
    samples = out(1_000 + 6 * period)  # three states out at 6 periods, unanswered
    for _ in range(3):
        reference.step((0.1, 0.2))
    assert samples[-1].state == reference.state and samples[-1].applied == (0.1, 0.2)
    out(1_000 + 10 * period)  # 4 periods after they went out: still held
    for _ in range(4):
        reference.step((0.1, 0.2))
    assert not run.timed_out and run.plant.state == reference.state
    out(1_000 + 20 * period)  # 14 periods after: zero torque from the 5th period on
    assert run.timed_out
    reference.step((0.1, 0.2))  # the period that begins 4 periods after they went out
    for _ in range(9):
        reference.step((0.0, 0.0))
    assert run.plant.state == reference.state
    with pytest.raises(FellBehindError, match='fell 1001 periods behind'):  # it would skip time
        run.advance(1_000 + (20 + MAX_BURST + 1) * period)
    assert run.plant.state == reference.state
    # A period is held at the last command received by the time it began, however early (ahead
    # of its time) or late (in a burst) it is integrated: a command received during a period
    # acts from the next (ros2_control's read, update, write).
    ahead, reference = FreeRun(plant(), period, 0, (0.01, -0.01), 5 * period), plant()
    ahead.advance(0)  # the state at start
    assert ahead.next_due_ns == period
    (first,) = ahead.advance(ahead.next_due_ns)  # period 0 → 1, ahead of its time
    ahead.command((0.1, 0.2), '', period // 2)  # during period 0 → 1: acts from 1 → 2
    ahead.command((0.3, 0.4), '', period + period // 2)  # during 1 → 2: acts from 2 → 3
    samples = [first, *ahead.advance(3 * period)]  # 1 → 2 and 2 → 3, late, in one burst
    assert [s.applied for s in samples] == [(0.01, -0.01), (0.1, 0.2), (0.3, 0.4)]
    for tau in ((0.01, -0.01), (0.1, 0.2), (0.3, 0.4)):
        reference.step(tau)
    assert ahead.plant.state == reference.state


def test_the_command_timeout_runs_from_a_state_sent_after_the_command(paper_config):
    """A state reported sent before the last command was received does not start the wait.

    Reference: the timeout rule of fjr_sim.free_run written out: with a 5-period timeout and
    the waiting started by the state sent at 3 periods (not by the one sent at 1, before the
    command came at 2), the periods beginning at 8 periods or later are at zero torque.
    """
    c = paper_config
    period = c.controller.period_ns
    run = FreeRun(Plant(c.robot, c.motor, c.plant, 0.0, period, (0.2, 1.2, 0.2, 1.2, 0, 0, 0, 0)),
                  period, 0, (0.0, 0.0), timeout_ns=5 * period)
    run.command((0.1, 0.2), '', 0)
    _, first = run.advance(period)  # the start, then period 0 → 1
    run.command((0.3, 0.4), '', 2 * period)
    run.sent(first, period)  # reported after the command came, but sent before it
    (second,) = run.advance(3 * period)[-1:]
    run.sent(second, 3 * period)
    samples = run.advance(10 * period)
    applied = {s.stamp_ns // period: s.applied for s in samples}
    assert applied[8] == (0.3, 0.4) and applied[9] == (0.0, 0.0), applied


def waiting_from_the_first_period(c):
    """A FreeRun with a 5-period timeout, a command at 0, its first period's state sent at 1.

    (run, samples so far, period [ns]).
    """
    period = c.controller.period_ns
    run = FreeRun(Plant(c.robot, c.motor, c.plant, 0.0, period, (0.2, 1.2, 0.2, 1.2, 0, 0, 0, 0)),
                  period, 0, (0.0, 0.0), timeout_ns=5 * period)
    run.command((0.1, 0.2), '', 0)
    samples = run.advance(period)  # the start, then period 0 → 1
    run.sent(samples[-1], period)
    return run, samples, period


def test_after_a_timeout_a_new_command_holds_from_the_period_after_it_came(paper_config):
    """Zero torque stays over the periods of a burst that began before the command came.

    Reference: the timeout rule of fjr_sim.free_run written out: a 5-period timeout started by
    the state sent at 1 period, so the period beginning at 6 is at zero torque; a command
    received at 8.5 periods, the periods from 7 integrated late in one burst: 7 and 8 still at
    zero, 9 and 10 with the command.
    """
    run, samples, period = waiting_from_the_first_period(paper_config)
    samples += run.advance(7 * period)  # to 7: the period beginning at 6 timed out
    assert run.timed_out
    run.command((0.3, 0.4), '', 8 * period + period // 2)
    assert run.timed_out  # not held yet: no period began since it came
    samples += run.advance(11 * period)  # periods 7 … 10, late, in one burst
    applied = {s.stamp_ns // period - 1: s.applied for s in samples[1:]}  # by period start
    assert [applied[k] for k in range(5, 11)] == [(0.1, 0.2), *[(0.0, 0.0)] * 3,
                                                 (0.3, 0.4), (0.3, 0.4)], applied
    assert not run.timed_out


def test_a_burst_that_reaches_the_timeout_before_the_command_came_goes_to_zero(paper_config):
    """The wait in force when a period began decides it, though the command came before the call.

    Reference: the timeout rule of fjr_sim.free_run written out: a 5-period timeout started by
    the state sent at 1 period; a command received at 8.5 periods, before the periods from 1
    are integrated late in one burst: 1 to 5 with the first command, 6 to 8 at zero (their
    wait had reached the timeout), 9 and 10 with the new command. Before, the command's
    receipt ended the wait for the whole burst: no period went to zero.
    """
    run, samples, period = waiting_from_the_first_period(paper_config)
    run.command((0.3, 0.4), '', 8 * period + period // 2)
    samples += run.advance(11 * period)  # periods 1 … 10, late, in one burst
    applied = {s.stamp_ns // period - 1: s.applied for s in samples[1:]}  # by period start
    assert [applied[k] for k in range(0, 11)] == [*[(0.1, 0.2)] * 6, *[(0.0, 0.0)] * 3,
                                                 (0.3, 0.4), (0.3, 0.4)], applied
    assert not run.timed_out


def test_the_emulated_arm_counts_how_late_its_states_went_out(paper_config):
    """From a tag's first command on; reference: numpy's percentiles of the delays, to one bin.

    A new tag (a reset controller) starts the count again.
    """
    c = paper_config
    period = c.controller.period_ns
    run = FreeRun(Plant(c.robot, c.motor, c.plant, 0.0, period, (0.2, 1.2, 0.2, 1.2, 0, 0, 0, 0)),
                  period, 0, (0.0, 0.0), timeout_ns=5 * period)
    for sample in run.advance(3 * period):  # before any command: start-up, not counted
        run.sent(sample, sample.stamp_ns + 40 * period)
    assert run.punctuality()['states_sent'] == 0
    run.command((0.1, 0.2), '/controller#1.0')
    for sample in run.advance(4 * period):  # the first controller's, then it is reset
        run.sent(sample, sample.stamp_ns + 40 * period)
    assert run.punctuality()['states_sent'] == 1
    run.command((0.1, 0.2), '/controller#1.1')
    delays = np.random.default_rng(3).exponential(0.2 * period, 400).astype(int)
    delays[::50] = 2 * period  # at least 8 of them more than a period late
    for k, delay in enumerate(delays):
        (sample,) = run.advance((5 + k) * period)
        run.sent(sample, sample.stamp_ns + int(delay))
    p = run.punctuality()
    after = np.count_nonzero(delays > period)
    assert p['states_sent'] == 400 and after >= 8 and p['sent_after_period_share'] == after / 400
    for q in (50, 99):
        assert abs(p[f'sent_late_p{q}_ms'] * 1e6 - np.percentile(delays, q)) <= BIN_NS
    assert p['sent_late_max_ms'] == delays.max() / 1e6


def test_timing_percentiles_and_counts():
    """Reference: numpy's percentiles of the same latencies, to one bin; counted gaps."""
    rng = np.random.default_rng(5)
    period = 1_000_000
    timing = Timing(period)
    latencies = rng.gamma(2.0, 150_000.0, size=5000).astype(np.int64)
    stamp = 0
    for k, latency in enumerate(latencies):
        stamp += period if k % 100 else 3 * period  # a late state every 100
        timing.state(stamp)
        timing.answered_state(stamp, stamp + 10, stamp + int(latency))
    timing.state(stamp)  # a duplicate, unanswered
    s = timing.summary()
    assert abs(s['latency_p50_ms'] * 1e6 - np.percentile(latencies, 50)) <= BIN_NS
    assert abs(s['latency_p99_ms'] * 1e6 - np.percentile(latencies, 99)) <= BIN_NS
    assert s['latency_max_ms'] == latencies.max() / 1e6
    assert s['arrival_p50_ms'] == s['arrival_p99_ms'] == 10 / 1e6  # every state 10 ns after
    assert s['late_states'] == 49 and s['duplicated_states'] == 1
    assert s['unanswered_within_period'] == int((latencies > period).sum()) + 1
    assert s['transport_p99_ms'] == 0 and timing.transport.count == 0  # no middleware times


def test_timing_splits_the_arrival_at_the_middlewares_timestamps():
    """Reference: the differences of the given times, each in its own figure, to one bin."""
    timing = Timing(1_000_000)
    for k in range(100):
        stamp = k * 1_000_000
        timing.state(stamp)
        timing.answered_state(stamp, stamp + 70_000, stamp + 200_000, stamp + 10_000,
                              stamp + 40_000)
    s = timing.summary()
    for name, ns in (('sent', 10_000), ('transport', 30_000), ('handoff', 30_000),
                     ('arrival', 70_000), ('processing', 130_000)):
        assert s[f'{name}_p50_ms'] == s[f'{name}_p99_ms'] == ns / 1e6, name


def test_histogram_percentiles_across_blocks():
    """Reference: numpy's inverted-CDF percentile of the same values, its bin's upper edge.

    Values from 0 to past LONGEST_NS, so that they fall in many of the blocks a percentile
    sums first, in the last bin, and on block edges.
    """
    rng = np.random.default_rng(11)
    values = np.concatenate([rng.gamma(2.0, 3e5, 4000), rng.uniform(0, 1.2 * LONGEST_NS, 300),
                             np.arange(1, 40) * BLOCK * BIN_NS]).astype(np.int64)
    histogram = Histogram()
    for value in values:
        histogram.add(value)
    clipped = np.minimum(values, LONGEST_NS)
    for q in (0.5, 1, 25, 50, 90, 99, 99.9, 100):
        at = np.percentile(clipped, q, method='inverted_cdf')
        expected = min((int(at) // BIN_NS + 1) * BIN_NS, values.max())
        assert histogram.percentile(q) == expected, q


def feasible_below(limit):
    """A feasibility function: passes below `limit` [kg]."""
    class Outcome:
        def __init__(self, passed):
            self.passed = passed
    return lambda m: Outcome(m < limit)


@pytest.mark.parametrize('limit', [0.0, 0.3, 1.234, 7.77])
def test_the_guided_search_follows_the_studys_rule(limit):
    """Proposing what fjr_dlcc.search would try (probes off), it ends at the same DLCC."""
    guided = GuidedSearch(0.25, 0.005, 10.0)
    passes = feasible_below(limit)
    while (m := guided.proposal()) is not None:
        guided.report(m, passes(m).passed)
    reference = search(passes, 0.25, 0.005, 10.0, probe_steps=0)
    assert guided.dlcc == reference.dlcc
    assert [m for m, _ in guided.trials] == [m for m, _ in reference.trials]


def test_the_guided_search_goes_on_from_the_mass_mounted():
    """Another mass than proposed: the search goes on from what was run."""
    guided = GuidedSearch(0.5, 0.1, 5.0)
    guided.report(0.0, True)
    assert guided.proposal() == 0.5
    guided.report(0.6, True)  # mounted 0.6 kg instead
    assert guided.proposal() == pytest.approx(1.1)
    guided.report(1.1, False)
    assert guided.proposal() == pytest.approx(0.85)


def test_evaluate_stamped_at_the_samples_is_evaluate_samples(paper_config):
    """At the control samples, with the true states, both evaluations agree bit for bit."""
    setup = setup_trial(paper_config, 1.0)
    states, commands, reason, _ = simulate_fast(setup)
    reference = evaluate_samples(setup, states, commands, reason)
    stamped = evaluate_stamped(setup, setup.reference.times[:len(states)], states, commands)
    for name in ('tip', 'tip_d', 'tip_error', 'joint_utilization', 'tau'):
        assert np.array_equal(getattr(stamped, name), getattr(reference, name)), name
    assert stamped.complete


def test_a_real_time_loop_that_cannot_keep_up_yields_a_share_of_its_core():
    """DutyCap: busy all the time, it sleeps a fifth of each window; under its share, never.

    Reference: the share written out: 50 ms of work at most 0.8 of the wall time, so 12.5 ms of
    sleep per window; a clock that only the work and the sleeps advance.
    """
    now = [0]

    def sleep(s):
        now[0] += round(s * 1e9)

    cap = DutyCap(share=0.8, window_ns=50_000_000, clock=lambda: now[0], sleep=sleep)
    for _ in range(100):  # 100 ms of 1 ms ticks back to back
        now[0] += 1_000_000
        cap.worked(1_000_000)
    assert cap.yielded_ns == 2 * 12_500_000
    assert now[0] == 100_000_000 + 25_000_000
    light = DutyCap(share=0.8, window_ns=50_000_000, clock=lambda: now[0], sleep=sleep)
    for _ in range(100):  # 0.7 ms of work per 1 ms
        now[0] += 1_000_000
        light.worked(700_000)
    assert light.yielded_ns == 0


def test_a_run_whose_loop_did_not_keep_up_is_no_verdict():
    """timing_fault: over the share of late answers or the p99 bound, or no timing: a reason.

    Reference: the bounds written out (1 ms period: 10 % of the states and of the rate, p99
    3 ms).
    """
    period = 1_000_000
    kept_up = {'states': 8000, 'rate_hz': 1000.0, 'unanswered_share': 0.05,
               'latency_p99_ms': 1.5}
    assert timing_fault(kept_up, period, 0.1, 3.0) == ''
    assert timing_fault({**kept_up, 'rate_hz': 901.0}, period, 0.1, 3.0) == ''
    for rate in (899.0, 1101.0):  # a driver that skips states, or one at another rate
        assert f'came at {rate:.4g} Hz, not at controller.rate_hz 1000 Hz' in timing_fault(
            {**kept_up, 'rate_hz': rate}, period, 0.1, 3.0)
    assert 'did not keep up: 54.0%' in timing_fault({**kept_up, 'unanswered_share': 0.54},
                                                    period, 0.1, 3.0)
    assert 'latency p99 39.4 ms' in timing_fault({**kept_up, 'latency_p99_ms': 39.4}, period,
                                                 0.1, 3.0)
    assert 'no timing' in timing_fault({}, period, 0.1, 3.0)


def test_a_run_whose_capture_misses_a_sample_is_no_verdict():
    """capture_fault: every law torque the controller counted, and the state of each, or a reason.

    Reference: the counts written out (four states, the controller answered three).
    """
    final = {'final': True, 'answered': 3}
    states, law = [1, 2, 3, 4], [2, 3, 4]
    assert capture_fault(final, law, states) == ''
    assert '2 law torques of the 3' in capture_fault(final, law[1:], states)
    assert '1 of them without their state' in capture_fault(final, law, [1, 2, 4])
    assert 'final timing' in capture_fault({**final, 'final': False}, law, states)
    assert 'final timing' in capture_fault({}, law, states)
