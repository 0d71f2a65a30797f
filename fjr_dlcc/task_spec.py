"""The task section: a rest-to-rest motion whose largest payload fjr_dlcc.optimize finds.

    task:
      q_start: [0.0513, 1.4681]   # joint angles at rest at t = 0, chain order [rad]
      q_end: [0.3833, 1.5745]     # joint angles at rest at t = T [rad]
      duration: 8.0               # T [s]

Optional: a study needs no task (every field empty means "no task"). The arm's joint count is
checked where the arm is known (`joint_angles`).
"""

from dataclasses import dataclass

from fjr_sim.schema import POSITIVE, ConfigError, numbers, optional, validate_fields


@dataclass(frozen=True)
class TaskSpec:
    """Rest at q_start at t = 0, rest at q_end at t = T; the path between them is free."""

    q_start: tuple = numbers('joint angles at rest at t = 0, one per joint in chain order '
                             '[rad]', ())
    q_end: tuple = numbers('joint angles at rest at t = duration, one per joint in chain '
                           'order [rad]', ())
    duration: float = optional('time T from rest at q_start to rest at q_end [s]', **POSITIVE)

    def __post_init__(self):
        validate_fields(self, 'task')
        if not self.given:
            return
        missing = [f'task.{name}' for name in ('q_start', 'q_end', 'duration')
                   if getattr(self, name) in ((), None)]
        if missing:
            raise ConfigError(f'missing key(s) {", ".join(missing)}: a task needs q_start, '
                              'q_end and duration')
        if len(self.q_end) != len(self.q_start):
            raise ConfigError(f'task.q_end has {len(self.q_end)} values, task.q_start '
                              f'{len(self.q_start)}: give one angle per joint in both')
        if self.q_end == self.q_start:
            raise ConfigError(f'task.q_end equals task.q_start ({list(self.q_start)} rad): a '
                              'rest-to-rest task needs a motion')

    @property
    def given(self):
        """Whether the configuration sets a task at all."""
        return bool(self.q_start or self.q_end or self.duration is not None)

    def joint_angles(self, n):
        """(q_start, q_end) for an arm of n joints; ConfigError naming the key otherwise."""
        if not self.given:
            raise ConfigError('the configuration has no task: set task.q_start, task.q_end '
                              '[rad] and task.duration [s] (config/paper_task.yaml is one)')
        for name in ('q_start', 'q_end'):
            values = getattr(self, name)
            if len(values) != n:
                raise ConfigError(f'task.{name} has {len(values)} values; the arm has {n} '
                                  'joints (give one angle per joint, in chain order)')
        return self.q_start, self.q_end
