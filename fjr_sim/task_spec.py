"""The task section: a rest-to-rest motion whose largest payload fjr_dlcc.optimize finds.

    task:
      q_start: [0.0513, 1.4681]   # joint angles at rest at t = 0, chain order [rad]
      q_end: [0.3833, 1.5745]     # joint angles at rest at t = T [rad]
      duration: 8.0               # T [s]

Either end may instead be a pose of the tip frame (`tip_start`, `tip_end`: the values of
`tip_coordinates`, by default x and y [m]), which fjr_dlcc.task_poses turns into joint angles
by the inverse kinematics of cartesian paths (fjr_sim.ik) from `seed_q`, which chooses the
branch. Optional: a study needs no task (every field empty means "no task"). The arm's joint
count and the poses' reach are checked where the arm is known (fjr_dlcc.task_poses).
"""

from dataclasses import dataclass

from fjr_sim.coordinates import COORDINATES
from fjr_sim.schema import POSITIVE, ConfigError, number, numbers, optional, validate_fields

ENDS = (('q_start', 'tip_start'), ('q_end', 'tip_end'))


@dataclass(frozen=True)
class TaskSpec:
    """Rest at the start at t = 0, rest at the end at t = T; the path between them is free."""

    q_start: tuple = numbers('joint angles at rest at t = 0, one per joint in chain order '
                             '[rad]', ())
    q_end: tuple = numbers('joint angles at rest at t = duration, one per joint in chain '
                           'order [rad]', ())
    tip_start: tuple = numbers('instead of q_start: the tip frame at rest at t = 0, the values '
                               'of tip_coordinates [m, rad]', ())
    tip_end: tuple = numbers('instead of q_end: the tip frame at rest at t = duration, the '
                             'values of tip_coordinates [m, rad]', ())
    tip_coordinates: tuple = numbers("the coordinates of tip_start and tip_end, in their order: "
                                     "the tip frame's origin x, y, z [m], its fixed-axis angles "
                                     'roll, pitch, yaw [rad]', ('x', 'y'), choices=COORDINATES)
    seed_q: tuple = numbers('with tip_start or tip_end: joint angles near them, one per joint '
                            'in chain order, that choose the inverse-kinematics branch [rad]',
                            ())
    duration: float = optional('time T from rest at the start to rest at the end [s]',
                               **POSITIVE)
    band_reserve: float = number("the share of each motor's band, at each edge, the path "
                                 'leaves to the feedback: the optimizer keeps |τ + (τs/ω0)·θ̇| '
                                 '≤ (1 − band_reserve)·τs (eq. 9) [-]', 0.0, 0.0, 1.0,
                                 hi_open=True)

    def __post_init__(self):
        validate_fields(self, 'task')
        if not self.given:
            return
        missing = [' or '.join(f'task.{name}' for name in end) for end in ENDS
                   if not any(getattr(self, name) for name in end)]
        if self.duration is None:
            missing.append('task.duration')
        if missing:
            raise ConfigError(f'missing key(s) {", ".join(missing)}: a task needs its start, '
                              'its end and its duration')
        for joints, tip in ENDS:
            if getattr(self, joints) and getattr(self, tip):
                raise ConfigError(f'task.{joints} and task.{tip} are both given: an end is '
                                  'joint angles or a tip pose')
        self._check_tips()
        if len(self.q_end) != len(self.q_start) and self.q_start and self.q_end:
            raise ConfigError(f'task.q_end has {len(self.q_end)} values, task.q_start '
                              f'{len(self.q_start)}: give one angle per joint in both')
        for kind in ('q', 'tip'):
            start, end = getattr(self, f'{kind}_start'), getattr(self, f'{kind}_end')
            if start and start == end:
                raise ConfigError(f'task.{kind}_end equals task.{kind}_start ({list(start)} '
                                  f'{"rad" if kind == "q" else "m, rad"}): a rest-to-rest task '
                                  'needs a motion')

    def _check_tips(self):
        """Refuse tip poses that do not match tip_coordinates, or that lack seed_q."""
        coordinates = self.tip_coordinates
        if len(set(coordinates)) != len(coordinates):
            raise ConfigError('task.tip_coordinates names a coordinate twice: '
                              f'{list(coordinates)}')
        tips = [name for name in ('tip_start', 'tip_end') if getattr(self, name)]
        for name in tips:
            values = getattr(self, name)
            if len(values) != len(coordinates):
                raise ConfigError(f'task.{name} has {len(values)} values for the '
                                  f'{len(coordinates)} task.tip_coordinates '
                                  f'({", ".join(coordinates)}): give one value per coordinate')
        if tips and not self.seed_q:
            raise ConfigError(f'task.seed_q is needed with task.{tips[0]}: joint angles near the '
                              'pose, which choose the inverse-kinematics branch')
        if self.seed_q and not tips:
            raise ConfigError('task.seed_q is for tip poses (task.tip_start, task.tip_end); '
                              'this task gives joint angles')

    @property
    def given(self):
        """Whether the configuration sets a task at all."""
        return bool(self.q_start or self.q_end or self.tip_start or self.tip_end or self.seed_q
                    or self.duration is not None)
