"""The controller's section of the configuration: which law, its gains, rate and model.

Pure schema, as every section is (fjr_sim.params assembles them): the laws themselves live in
fjr_controller.laws, which registers one module per name of METHODS.
"""

from dataclasses import dataclass

from fjr_sim.schema import (
    NON_NEGATIVE,
    ConfigError,
    choice,
    flag,
    number,
    numbers,
    validate_fields,
)

# The control laws a config may name, in the study's default order: each is the module
# fjr_controller.laws.<name> (its registry is built from this tuple).
METHODS = ('link_fl', 'rotor_fl', 'joint_fl', 'feedforward')
INITIAL_STATES = ('design', 'rest')


@dataclass(frozen=True)
class ControllerSpec:
    """Which control law, its gains and rate, and what its model knows."""

    method: str = choice('control law', 'link_fl', METHODS)
    poles: tuple = numbers('closed-loop poles, one value repeats for every pole [1/s]',
                           (-10.0,))
    gains: tuple = numbers('explicit gains k0..k3 (rotor_fl: kp, kd); empty: from poles', ())
    rate_hz: float = number('control rate; the period must be a whole number of ns [Hz]',
                            1000.0, 0.0, 1e6, lo_open=True)
    initial_state: str = choice('design: springs as the design model predicts; rest: unloaded',
                                'design', INITIAL_STATES)
    model_knows_payload: bool = flag("the controller's model carries the true payload", True)
    model_payload: float = number("payload in the controller's model when it does not know the "
                                  'true one [kg]', 0.0, **NON_NEGATIVE)
    predict_steps: int = number('periods the law looks ahead: it acts on the state its model '
                                'predicts that many periods after the one it sees, under the '
                                'commands it sent; compensates a delay of as many periods '
                                '(0: none) [-]', 0, 0, 100, integer=True)

    def __post_init__(self):
        validate_fields(self, 'controller')
        if not self.poles and not self.gains:
            raise ConfigError('controller.poles and controller.gains are both empty')
        period_ns = 1e9 / self.rate_hz
        if abs(period_ns - round(period_ns)) > 1e-6:
            raise ConfigError(
                f'controller.rate_hz = {self.rate_hz!r} gives a period of {period_ns!r} ns; '
                'the control period must be a whole number of nanoseconds (e.g. 1000, 2000, 500)')

    @property
    def period_ns(self):
        """Control period [ns]."""
        return round(1e9 / self.rate_hz)
