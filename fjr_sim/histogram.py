"""Latencies in constant memory: a histogram of nanoseconds, percentiles exact to a bin (pure).

The controller's timing (fjr_controller.timing) and the emulated arm's punctuality
(fjr_sim.free_run) count their latencies here, for runs of any length. A percentile is read
while the loop runs (a timing status every second, under the loop's lock), so it must be quick:
the bins are grouped in blocks whose totals are kept too, and a percentile sums the block
totals, then the bins of one block.
"""

import numpy as np

BIN_NS = 1_000  # histogram bin [ns]
LONGEST_NS = 100_000_000  # latencies beyond go to the last bin (the largest is kept) [ns]
BLOCK = 1_000  # bins per block


class Histogram:
    """Counts of nanosecond values in BIN_NS bins; percentiles exact to a bin."""

    def __init__(self):
        bins = LONGEST_NS // BIN_NS + 1
        self.counts = np.zeros(bins, dtype=np.int64)
        self.block_counts = np.zeros(-(-bins // BLOCK), dtype=np.int64)
        self.count = 0
        self.largest = 0

    def add(self, ns):
        """Count one value [ns] (negative ones as 0)."""
        ns = max(int(ns), 0)
        k = min(ns // BIN_NS, len(self.counts) - 1)
        self.counts[k] += 1
        self.block_counts[k // BLOCK] += 1
        self.count += 1
        self.largest = max(self.largest, ns)

    def percentile(self, q):
        """The q-th percentile [ns] (upper edge of its bin), 0 if empty."""
        if not self.count:
            return 0
        target = q / 100.0 * self.count
        totals = np.cumsum(self.block_counts)
        b = int(np.searchsorted(totals, target))
        before = int(totals[b - 1]) if b else 0
        block = self.counts[b * BLOCK:(b + 1) * BLOCK]
        k = b * BLOCK + int(np.searchsorted(np.cumsum(block), target - before))
        return min((k + 1) * BIN_NS, self.largest)
