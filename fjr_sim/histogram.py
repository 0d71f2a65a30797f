"""Latencies in constant memory: a histogram of nanoseconds, percentiles exact to a bin (pure).

The controller's timing (fjr_controller.timing) and the emulated arm's punctuality
(fjr_sim.free_run) count their latencies here, for runs of any length.
"""

import numpy as np

BIN_NS = 1_000  # histogram bin [ns]
LONGEST_NS = 100_000_000  # latencies beyond go to the last bin (the largest is kept) [ns]


class Histogram:
    """Counts of nanosecond values in BIN_NS bins; percentiles exact to a bin."""

    def __init__(self):
        self.counts = np.zeros(LONGEST_NS // BIN_NS + 1, dtype=np.int64)
        self.count = 0
        self.largest = 0

    def add(self, ns):
        """Count one value [ns] (negative ones as 0)."""
        ns = max(int(ns), 0)
        self.counts[min(ns // BIN_NS, len(self.counts) - 1)] += 1
        self.count += 1
        self.largest = max(self.largest, ns)

    def percentile(self, q):
        """The q-th percentile [ns] (upper edge of its bin), 0 if empty."""
        if not self.count:
            return 0
        k = int(np.searchsorted(np.cumsum(self.counts), q / 100.0 * self.count))
        return min((k + 1) * BIN_NS, self.largest)
