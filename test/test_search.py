"""fjr_dlcc.search on synthetic feasibility functions whose threshold is known exactly.

Reference: the threshold `thr` of `passed = m <= thr` (or the union of intervals) chosen in the
test. The steps are powers of two, so every grid payload k·step and every bisection midpoint is
exact in binary floating point and the expected payloads are exact, not approximate.
"""

import math
from typing import NamedTuple

import pytest

from fjr_dlcc.search import search


class Outcome(NamedTuple):
    """What `search` needs of an outcome (`passed`), plus the payload it was evaluated at."""

    payload: float
    passed: bool


def monotone(thr):
    """Feasible exactly on [0, thr]."""
    return lambda m: Outcome(m, m <= thr)


def union(*intervals):
    """Feasible exactly on the union of the closed intervals (lo, hi)."""
    return lambda m: Outcome(m, any(lo <= m <= hi for lo, hi in intervals))


class Recorder:
    """Wraps a feasibility function and logs every call, in order."""

    def __init__(self, feasible):
        self.feasible = feasible
        self.calls = []

    def __call__(self, payload):
        outcome = self.feasible(payload)
        self.calls.append((payload, outcome))
        return outcome


def trial_bound(thr, step, tolerance, probe_steps):
    """Most trials a search of threshold `thr` below max_payload may take.

    Increasing phase: payloads 0, step, …, K·step with K = floor(thr/step) + 1 the first grid
    point above thr (it fails): K + 1 trials; then at most `probe_steps` probes; then bisection
    of a bracket of width `step` until it is ≤ `tolerance`: ceil(log2(step/tolerance)) trials.
    (For thr off the grid floor(thr/step) + 2 = ceil(thr/step) + 1; on the grid it is one more.)
    """
    return (math.floor(thr / step) + 2 + probe_steps
            + math.ceil(math.log2(step / tolerance)))


@pytest.mark.parametrize(('step', 'tolerance'), [(0.25, 0.005), (0.5, 0.05), (0.125, 2 ** -10)])
@pytest.mark.parametrize('thr', [0.0, 0.1, 0.25, 0.8, 1.0, 1.73, 1.999, 2.0, 3.3])
def test_monotone_threshold_found_to_tolerance(thr, step, tolerance):
    """The DLCC satisfies thr − tol < dlcc ≤ thr, within a bounded number of trials.

    Reference: the threshold thr itself; tolerance: the search's own `tolerance`, exactly
    (the bracket [dlcc, failing_payload] contains thr and is at most tolerance wide).
    """
    probe_steps = 2
    evaluate = Recorder(monotone(thr))
    result = search(evaluate, step, tolerance, max_payload=20.0, probe_steps=probe_steps)
    assert thr - tolerance < result.dlcc <= thr
    assert thr < result.failing_payload <= result.dlcc + tolerance
    assert result.passing == Outcome(result.dlcc, True)
    assert result.failing == Outcome(result.failing_payload, False)
    assert result.non_monotonic == []
    assert not any('non-monotonic' in n for n in result.notes)
    assert len(result.trials) <= trial_bound(thr, step, tolerance, probe_steps)
    # The increasing phase walks the grid 0, step, … up to the first failure, in order.
    first_fail = math.floor(thr / step) + 1
    assert [m for m, _ in result.trials[:first_fail + 1]] == [k * step
                                                             for k in range(first_fail + 1)]
    # Then the probes, one and two steps above the first failure.
    assert [m for m, _ in result.trials[first_fail + 1:first_fail + 1 + probe_steps]] == [
        (first_fail + j) * step for j in range(1, probe_steps + 1)]


@pytest.mark.parametrize('thr', [0.0, 0.8, 1.0, 1.73])
def test_every_evaluation_recorded_in_order(thr):
    """`trials` is exactly the sequence of calls, with the outcome each call returned."""
    evaluate = Recorder(monotone(thr))
    result = search(evaluate, 0.25, 0.005, 20.0)
    assert result.trials == evaluate.calls
    assert all(a[1] is b[1] for a, b in zip(result.trials, evaluate.calls))
    assert len({m for m, _ in result.trials}) == len(result.trials)  # no payload tried twice


def test_on_grid_threshold_is_found_exactly():
    """A threshold on the grid is found exactly: every bisection midpoint above it fails."""
    result = search(monotone(1.0), 0.25, 0.005, 20.0)
    assert result.dlcc == 1.0
    assert result.failing_payload == 1.0 + 0.25 / 64  # six halvings of 0.25 (≤ 0.005)
    assert len(result.trials) == 6 + 2 + 6  # 0 … 1.25, two probes, six bisections


def test_threshold_zero():
    """Only payload 0 is feasible: dlcc = 0 with a failure within the tolerance above it."""
    result = search(monotone(0.0), 0.25, 0.005, 20.0)
    assert result.dlcc == 0.0
    assert result.passing == Outcome(0.0, True)
    assert 0.0 < result.failing_payload <= 0.005


def test_failure_at_zero_payload():
    """The arm fails unloaded: one trial, dlcc 0, no passing outcome, a note says why."""
    evaluate = Recorder(lambda m: Outcome(m, False))
    result = search(evaluate, 0.25, 0.005, 20.0)
    assert result.trials == evaluate.calls == [(0.0, Outcome(0.0, False))]
    assert result.dlcc == 0.0
    assert result.passing is None
    assert result.failing == Outcome(0.0, False)
    assert result.failing_payload == 0.0
    assert any('no payload' in n for n in result.notes)


@pytest.mark.parametrize('thr', [2.0, 2.1, 50.0])
def test_threshold_at_or_above_max_payload(thr):
    """Nothing fails up to max_payload = 2: dlcc = 2 (the last grid point), no failure, a note.

    Reference: the grid 0, 0.25, …, 2.0 (9 trials, nothing else).
    """
    evaluate = Recorder(monotone(thr))
    result = search(evaluate, 0.25, 0.005, 2.0)
    assert [m for m, _ in result.trials] == [0.25 * k for k in range(9)]
    assert result.dlcc == 2.0
    assert result.passing == Outcome(2.0, True)
    assert result.failing is None and result.failing_payload is None
    assert any('no trial failed' in n and '2 kg' in n for n in result.notes)


def test_max_payload_off_grid_is_not_exceeded():
    """max_payload = 1.1 (off the step grid): no trial is run above it."""
    result = search(monotone(5.0), 0.25, 0.005, 1.1)
    assert max(m for m, _ in result.trials) <= 1.1
    assert result.dlcc == 1.0


def test_probes_not_run_above_max_payload():
    """The first failure is at the last grid point below max_payload: probes would exceed it."""
    evaluate = Recorder(monotone(1.9))
    result = search(evaluate, 0.25, 0.005, 2.0)
    assert max(m for m, _ in result.trials) == 2.0
    assert 1.9 - 0.005 < result.dlcc <= 1.9


@pytest.mark.parametrize(('intervals', 'probes_passing'), [
    (((0.0, 1.0), (1.3, 1.6)), [1.5]),          # probes at 1.5 (pass) and 1.75 (fail)
    (((0.0, 1.0), (1.4, 2.0)), [1.5, 1.75]),    # both probes pass
    (((0.0, 1.1), (1.7, 1.8)), [1.75]),         # first failure 1.25, probes 1.5 and 1.75
])
def test_non_monotonic_feasibility_reported(intervals, probes_passing):
    """Passing probes above the first failure are listed and noted; the DLCC stays below it.

    Reference: the intervals chosen here; the DLCC is the threshold of the first interval to the
    tolerance (thr − tol < dlcc ≤ thr), not the later feasible island.
    """
    evaluate = Recorder(union(*intervals))
    result = search(evaluate, 0.25, 0.005, 20.0)
    assert result.non_monotonic == probes_passing
    note = next(n for n in result.notes if 'non-monotonic' in n)
    for m in probes_passing:
        assert f'{m:g}' in note
    thr = intervals[0][1]
    assert thr - 0.005 < result.dlcc <= thr
    assert result.failing_payload <= result.dlcc + 0.005
    assert result.trials == evaluate.calls


def test_probe_steps_zero_does_not_probe():
    """With probe_steps = 0 the island above the first failure is not visited (documented)."""
    result = search(union((0.0, 1.0), (1.3, 1.6)), 0.25, 0.005, 20.0, probe_steps=0)
    assert result.non_monotonic == []
    assert all(m <= 1.25 for m, _ in result.trials)


def test_a_tolerance_below_the_float_spacing_stops_at_adjacent_floats():
    """A tolerance of 1e-300 kg (the study section refuses it; given to search here) ends it.

    Reference: math.nextafter. The bisection stops when the midpoint equals an end: the DLCC and
    the first failure are adjacent doubles around thr, within a bound on the trials (the bracket
    of 0.25 kg halves to the 2.2e-16 kg spacing near 1.73 kg in at most 60 steps), with a note.
    """
    thr = 1.73
    evaluate = Recorder(monotone(thr))
    result = search(evaluate, 0.25, 1e-300, max_payload=20.0, probe_steps=0)
    assert result.dlcc <= thr < result.failing_payload
    assert math.nextafter(result.dlcc, math.inf) == result.failing_payload
    assert len(result.trials) <= math.floor(thr / 0.25) + 2 + 60
    assert any('no floating-point payload lies between them' in n for n in result.notes)
    assert result.trials == evaluate.calls
