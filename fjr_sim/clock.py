"""Control-sample times in integer nanoseconds, so that every process computes identical floats."""

import numpy as np

from fjr_sim.schema import ConfigError


def sample_count(duration, period_ns, max_samples=None):
    """Number of control periods N in `duration` [s]: samples are k = 0 … N, t_N ≤ duration.

    With `max_samples` (path.max_samples): ConfigError, naming the bound, if N exceeds it; checked
    in floating point first, so that no duration is too long to count.
    """
    if max_samples is not None and not (duration * 1e9 / period_ns < max_samples + 1
                                        and round(duration * 1e9) // period_ns <= max_samples):
        raise ConfigError(
            f'path.duration = {duration:g} s at controller.rate_hz = {1e9 / period_ns:g} Hz is '
            f'{duration * 1e9 / period_ns:.4g} control samples, more than path.max_samples = '
            f'{max_samples} (raise path.max_samples for a longer trial)')
    return round(duration * 1e9) // period_ns


def sample_time(k, period_ns):
    """Time [s] of control sample k (an integer, or a float array of integers below 2⁵³).

    A float array gives the same times: k·period is rounded once either way.
    """
    return (k * period_ns) / 1e9


BLOCK = 1 << 16  # samples per block of a path's vectorized checks and reference [-]


def sample_blocks(duration, period_ns, max_samples):
    """(first k, times [s]) of the control samples k = 0 … N of `duration` [s], in blocks.

    ConfigError first if N exceeds `max_samples` (path.max_samples): nothing is built then.
    """
    stop = sample_count(duration, period_ns, max_samples) + 1
    for start in range(0, stop, BLOCK):
        yield start, sample_time(np.arange(start, min(start + BLOCK, stop), dtype=float),
                                 period_ns)
