"""The study's progress bar (tqdm, on stderr): searches done of all of them, with an ETA.

How many trials a search takes is known only once it ends, and an estimated total of trials
moves as searches end (its ETA then misleads), so the bar counts searches, whose number is
known from the start; the trials run so far and the last one's verdict are shown beside it.
"""

import sys


class Progress:
    """Searches done out of `searches`; the trials so far beside."""

    def __init__(self, searches, show=True, desc='DLCC study'):
        self.searches, self.done, self.trials = searches, 0, 0
        self._bar = None
        if show:
            from tqdm import tqdm

            self._bar = tqdm(total=searches, unit='search', desc=desc, file=sys.stderr,
                             dynamic_ncols=True)

    def trial(self, record):
        """One trial ended (serial runs): count and show it."""
        self.trials += 1
        if self._bar is None:
            return
        v = record.verdict
        draw = '' if record.draw is None else f' draw {record.draw}'
        self._bar.set_postfix_str(f'{self.trials} trials; {record.trial.method}{draw} '
                                  f'{record.payload:.4f} kg '
                                  f'{"pass" if v.passed else "fail: " + v.binding.name}')

    def task(self, trials, counted=True):
        """A search ended after `trials` trials; `counted`: they were counted by `trial`."""
        self.done += 1
        if not counted:
            self.trials += trials
        if self._bar is None:
            return
        if not counted:
            self._bar.set_postfix_str(f'{self.trials} trials')
        self._bar.update(1)

    def close(self):
        """Remove the bar."""
        if self._bar is not None:
            self._bar.close()
