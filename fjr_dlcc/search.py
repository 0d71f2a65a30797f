"""The DLCC search: increasing payload until a trial fails, then bisection to a tolerance.

`search` works on any `outcome = evaluate(payload)` whose outcome has a boolean `passed`, so it is
tested on synthetic feasibility functions and used on real trials alike. Every evaluation is kept.
"""

from dataclasses import dataclass, field


@dataclass
class SearchResult:
    """The largest feasible payload found and every evaluation on the way, in order."""

    dlcc: float  # largest payload that passed, below the first failure [kg]
    passing: object  # outcome at `dlcc` (None if even payload 0 failed)
    failing: object  # outcome of the lightest failure above it (None if none up to the max)
    failing_payload: float  # its payload [kg] (None if none)
    trials: list = field(default_factory=list)  # (payload, outcome) in evaluation order
    non_monotonic: list = field(default_factory=list)  # payloads that passed above a failure
    notes: list = field(default_factory=list)


def search(evaluate, step, tolerance, max_payload, probe_steps=2):
    """Threshold payload of `evaluate` [kg] to within `tolerance` [kg].

    Trials at 0, step, 2·step, … until one fails (or `max_payload` is passed), then
    `probe_steps` more steps above the failure to detect non-monotonic feasibility, then
    bisection between the last pass and the first failure until they are ≤ `tolerance` apart
    (or adjacent floating-point numbers, with a note).
    """
    result = SearchResult(0.0, None, None, None)

    def run(payload):
        outcome = evaluate(payload)
        result.trials.append((payload, outcome))
        return outcome

    zero = run(0.0)
    if not zero.passed:
        result.failing, result.failing_payload = zero, 0.0
        result.notes.append('the trial fails with no payload: the arm cannot follow this path')
        return result
    lo, lo_outcome = 0.0, zero
    k = 1
    while True:
        payload = k * step
        if payload > max_payload + 1e-12:
            result.dlcc, result.passing = lo, lo_outcome
            result.notes.append(f'no trial failed up to study.max_payload = {max_payload:g} kg')
            return result
        outcome = run(payload)
        if not outcome.passed:
            hi, hi_outcome = payload, outcome
            break
        lo, lo_outcome = payload, outcome
        k += 1
    for j in range(1, probe_steps + 1):
        probe = (k + j) * step
        if probe > max_payload + 1e-12:
            break
        if run(probe).passed:
            result.non_monotonic.append(probe)
    if result.non_monotonic:
        shown = ', '.join(f'{m:g}' for m in result.non_monotonic)
        result.notes.append(
            f'non-monotonic feasibility: the trial fails at {hi:g} kg but passes at {shown} kg; '
            'the DLCC reported is the threshold below the first failure')
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        if not lo < mid < hi:  # tolerance below the float spacing (study_spec refuses)
            result.notes.append(
                f'bisection stopped with {lo!r} and {hi!r} kg {hi - lo:.3g} kg apart, more '
                f'than the tolerance {tolerance:g} kg: no floating-point payload lies between '
                'them')
            break
        outcome = run(mid)
        if outcome.passed:
            lo, lo_outcome = mid, outcome
        else:
            hi, hi_outcome = mid, outcome
    result.dlcc, result.passing = lo, lo_outcome
    result.failing, result.failing_payload = hi_outcome, hi
    return result
