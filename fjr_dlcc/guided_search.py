"""The DLCC search on a real arm, one mounted payload at a time (pure).

The study's rule (fjr_dlcc.search): payloads 0, step, 2·step, … until a trial fails, then
bisection between the last pass and the first failure to the tolerance. On hardware a person
mounts each payload, and may mount another mass than the one proposed (the nearest plate they
have): `report` takes the mass actually run, so the search goes on from what was measured.
"""


class GuidedSearch:
    """Proposes the next payload [kg]; `report(mass, passed)` gives each trial's outcome."""

    def __init__(self, step, tolerance, max_payload):
        self.step, self.tolerance, self.max_payload = step, tolerance, max_payload
        self.trials = []  # (mass [kg], passed) in order
        self.passed_below = None  # the heaviest pass below every failure [kg]
        self.failed_above = None  # the lightest failure [kg]
        self.note = ''

    def proposal(self):
        """The payload to mount next [kg], or None when the search is done."""
        lo, hi = self.passed_below, self.failed_above
        if lo is None and hi is None:
            return 0.0
        if hi is None:
            nxt = lo + self.step
            if nxt > self.max_payload + 1e-12:
                self.note = f'no trial failed up to study.max_payload = {self.max_payload:g} kg'
                return None
            return nxt
        if lo is None:
            self.note = f'the trial fails at {hi:g} kg: the arm cannot carry any tried payload'
            return None
        if hi - lo <= self.tolerance:
            return None
        return 0.5 * (lo + hi)

    def report(self, mass, passed):
        """The trial with `mass` [kg] mounted passed (or not)."""
        self.trials.append((mass, passed))
        if passed:
            if self.failed_above is None or mass < self.failed_above:
                self.passed_below = mass if self.passed_below is None else max(
                    self.passed_below, mass)
        elif self.failed_above is None or mass < self.failed_above:
            self.failed_above = mass
            if self.passed_below is not None and self.passed_below >= mass:
                self.passed_below = max((m for m, ok in self.trials if ok and m < mass),
                                        default=None)

    @property
    def dlcc(self):
        """The experimental DLCC [kg]: the heaviest pass below the lightest failure (0 if none)."""
        return self.passed_below or 0.0
