"""The study's progress bar (tqdm, on stderr): trials done out of an estimated total, with an ETA.

How many trials a search takes is known only once it ends, so the total is an estimate: finished
searches count what they ran, the others the mean of the finished ones of their kind (before any
finished, a guess from the search settings).
"""

import math
import sys


def search_trials_guess(study):
    """Trials a search takes if its first failure comes at the 5th step (a rough prior)."""
    bisections = max(0, math.ceil(math.log2(study.payload_step / study.tolerance)))
    return 1 + 5 + study.probe_steps + bisections


class Progress:
    """Trials done against the estimated total of `kinds` (one kind name per task)."""

    def __init__(self, kinds, guess, show=True, desc='DLCC study'):
        self._kinds = list(kinds)
        self._guess = guess
        self._done = {}  # task index -> trials it ran
        self._bar = None
        if show:
            from tqdm import tqdm

            self._bar = tqdm(total=self._estimate(), unit='trial', desc=desc, file=sys.stderr,
                             dynamic_ncols=True)

    def _estimate(self):
        means = {}
        for kind in set(self._kinds):
            counts = [n for i, n in self._done.items() if self._kinds[i] == kind]
            means[kind] = sum(counts) / len(counts) if counts else self._guess
        return round(sum(self._done.get(i, means[k]) for i, k in enumerate(self._kinds)))

    def trial(self, record):
        """One trial ended (serial runs): show it."""
        if self._bar is None:
            return
        v = record.verdict
        draw = '' if record.draw is None else f' draw {record.draw}'
        self._bar.set_postfix_str(f'{record.trial.method}{draw} {record.payload:.4f} kg '
                                  f'{"pass" if v.passed else "fail: " + v.binding.name}')
        self._bar.update(1)

    def task(self, index, trials, counted=True):
        """Task `index` ended after `trials` trials; `counted`: its trials were shown already."""
        self._done[index] = trials
        if self._bar is None:
            return
        self._bar.total = max(self._estimate(), self._bar.n + (0 if counted else trials))
        if not counted:
            self._bar.update(trials)
        self._bar.refresh()

    def close(self):
        """Remove the bar."""
        if self._bar is not None:
            self._bar.close()
