"""The study's section of the configuration: constraints and the payload search."""

from dataclasses import dataclass
import math

from fjr_sim.controller_spec import METHODS
from fjr_sim.schema import (
    POSITIVE,
    ConfigError,
    check_range,
    number,
    numbers,
    text,
    validate_fields,
)

MIN_TOLERANCE = 1e-6  # finest study.tolerance [kg]
# study.tolerance must also be at least this many floating-point spacings (math.ulp) of
# study.max_payload, so that every bisection midpoint lies strictly between its ends [-].
TOLERANCE_ULPS = 1024
MAX_STEPS = 10_000  # most payload steps study.max_payload / study.payload_step: one trial each


@dataclass(frozen=True)
class StudySpec:
    """The DLCC study: constraints and the payload search."""

    name: str = text('study name; recordings go to bags/<name>/', 'paper')
    methods: tuple = numbers('controllers to study', METHODS, choices=METHODS, min_length=1)
    r_p: float = number('allowed tip deviation from the desired point R_p [m]', 0.0079,
                        **POSITIVE)
    tolerance: float = number('bisection tolerance on the payload, at least 1e-6 kg and 1024 '
                              'floating-point spacings of max_payload [kg]', 0.005, MIN_TOLERANCE)
    payload_step: float = number('payload increment before the first failure, at least the '
                                 'tolerance [kg]', 0.25, **POSITIVE)
    max_payload: float = number('the search stops here, at least payload_step and at most '
                                '10000 payload steps [kg]', 20.0, **POSITIVE)
    probe_steps: int = number('steps tried above the first failure to detect non-monotonic '
                              'feasibility [-]', 2, 0, 100, integer=True)
    m_ref: float = number('reference mass of the coefficient method, eqs. 12-15 [kg]', 1.0,
                          **POSITIVE)

    def __post_init__(self):
        validate_fields(self, 'study')
        repeated = sorted({m for m in self.methods if self.methods.count(m) > 1})
        if repeated:
            raise ConfigError(f'study.methods lists {", ".join(repeated)} more than once')
        if not self.name or not self.name.replace('_', '').replace('-', '').isalnum():
            raise ConfigError(
                f'study.name = {self.name!r} must be letters, digits, "-" or "_" (a folder name)')
        check_range('study.payload_step', self.payload_step, self.tolerance)
        check_range('study.max_payload', self.max_payload, self.payload_step)
        check_search_bounds(self.tolerance, self.payload_step, self.max_payload)


def check_search_bounds(tolerance, payload_step, max_payload):
    """Refuse a search that floating point cannot resolve or that takes too many steps [kg]."""
    resolution = TOLERANCE_ULPS * math.ulp(max_payload)
    if tolerance < resolution:
        raise ConfigError(
            f'study.tolerance = {tolerance!r} kg is below {resolution:.3g} kg, {TOLERANCE_ULPS} '
            f'floating-point spacings of payloads near study.max_payload = {max_payload:g} kg: '
            'the bisection cannot resolve it (raise study.tolerance or lower study.max_payload)')
    steps = max_payload / payload_step
    if steps > MAX_STEPS:
        raise ConfigError(
            f'study.max_payload / study.payload_step = {max_payload:g} / {payload_step:g} kg is '
            f'{steps:.4g} payload steps, more than {MAX_STEPS} (a trial each): raise '
            'study.payload_step or lower study.max_payload')
