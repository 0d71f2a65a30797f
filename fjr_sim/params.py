"""Validated, frozen parameter sets of fjr, loaded from the one YAML file that drives every node.

The file is a ROS 2 parameters file (`/**: ros__parameters: {...}`) so that
`ros2 run fjr <node> --ros-args --params-file config/paper.yaml` reads it as it is; nested keys
become dotted ROS parameter names (`robot.l1`). SI units and radians everywhere.
"""

from dataclasses import MISSING, asdict, dataclass, field, fields
import math
from pathlib import Path

import yaml


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or outside its allowed range."""


def _check_range(name, value, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """Raise ConfigError unless `value` is a finite number in the interval from `lo` to `hi`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{name} must be a number, got {value!r}')
    if not math.isfinite(value):
        raise ConfigError(f'{name} must be finite, got {value!r}')
    below = value <= lo if lo_open else value < lo
    above = value >= hi if hi_open else value > hi
    if below or above:
        left = '(' if lo_open else '['
        right = ')' if hi_open else ']'
        raise ConfigError(f'{name} = {value!r} is outside the allowed range {left}{lo}, {hi}{right}')


def _check_choice(name, value, choices):
    if value not in choices:
        raise ConfigError(f'{name} = {value!r} is not one of {", ".join(map(repr, choices))}')


@dataclass(frozen=True)
class Robot:
    """Two-link planar arm with elastic joints (Spong's reduced model), horizontal plane."""

    l1: float  # link 1 length [m]
    l2: float  # link 2 length [m]
    m1: float  # link 1 mass [kg]
    m2: float  # link 2 mass [kg]
    lc1: float  # joint 1 to link 1 centre of mass [m]
    lc2: float  # joint 2 to link 2 centre of mass [m]
    I1: float  # link 1 inertia about its centre of mass [kg·m²]
    I2: float  # link 2 inertia about its centre of mass [kg·m²]
    m_ee: float  # end-effector point mass at the tip of link 2, without payload [kg]
    Jr: float  # rotor inertia reflected to the link side of the gear, both joints [kg·m²]
    K: float  # joint stiffness, both joints [N·m/rad]

    def __post_init__(self):
        for name in ('l1', 'l2', 'Jr', 'K'):
            _check_range(f'robot.{name}', getattr(self, name), 0.0, lo_open=True)
        for name in ('m1', 'm2', 'I1', 'I2', 'm_ee'):
            _check_range(f'robot.{name}', getattr(self, name), 0.0)
        _check_range('robot.lc1', self.lc1, 0.0, self.l1)
        _check_range('robot.lc2', self.lc2, 0.0, self.l2)


@dataclass(frozen=True)
class Motor:
    """DC motor torque–speed line (paper eq. 9), the same motor at both joints."""

    tau_stall: float  # stall torque [N·m]
    w_noload: float  # no-load speed [rad/s]

    def __post_init__(self):
        _check_range('motor.tau_stall', self.tau_stall, 0.0, lo_open=True)
        _check_range('motor.w_noload', self.w_noload, 0.0, lo_open=True)


ELBOWS = ('positive', 'negative')


@dataclass(frozen=True)
class PathSpec:
    """Desired tip path: polynomial coefficients per axis, ascending powers of t."""

    x: tuple  # x_d(t) = x[0] + x[1]·t + x[2]·t² + … [m, m/s, m/s², …]
    y: tuple  # y_d(t) likewise [m, m/s, m/s², …]
    duration: float  # T, the path runs over t in [0, T] [s]
    elbow: str = 'positive'  # sign of the elbow angle q2 along the path
    singularity_margin: float = 0.05  # smallest |sin q2| allowed along the path [-]

    def __post_init__(self):
        for axis in ('x', 'y'):
            coefficients = getattr(self, axis)
            if not isinstance(coefficients, (tuple, list)) or not coefficients:
                raise ConfigError(f'path.{axis} must be a non-empty list of coefficients')
            for i, c in enumerate(coefficients):
                _check_range(f'path.{axis}[{i}]', c)
            object.__setattr__(self, axis, tuple(float(c) for c in coefficients))
        _check_range('path.duration', self.duration, 0.0, lo_open=True)
        _check_choice('path.elbow', self.elbow, ELBOWS)
        _check_range('path.singularity_margin', self.singularity_margin, 0.0, 1.0, hi_open=True)


METHODS = ('link_fl', 'rotor_fl', 'joint_fl', 'feedforward')
INITIAL_STATES = ('design', 'rest')


@dataclass(frozen=True)
class ControllerSpec:
    """Which control law, its gains and rate, and what its model knows."""

    method: str = 'link_fl'  # one of METHODS
    poles: tuple = (-10.0,)  # closed-loop poles [1/s]; one value repeats for every pole
    gains: tuple = ()  # explicit gains (k0..k3 or kp, kd); empty: computed from poles
    rate_hz: float = 1000.0  # control rate [Hz]; the period must be a whole number of ns
    initial_state: str = 'design'  # 'design': springs as the design model predicts; 'rest'
    model_knows_payload: bool = True  # the controller's model carries the true payload
    model_payload: float = 0.0  # payload in the controller's model when it does not [kg]

    def __post_init__(self):
        _check_choice('controller.method', self.method, METHODS)
        object.__setattr__(self, 'poles', tuple(float(p) for p in self.poles))
        object.__setattr__(self, 'gains', tuple(float(k) for k in self.gains))
        for i, p in enumerate(self.poles):
            _check_range(f'controller.poles[{i}]', p)
        for i, k in enumerate(self.gains):
            _check_range(f'controller.gains[{i}]', k)
        if not self.poles and not self.gains:
            raise ConfigError('controller.poles and controller.gains are both empty')
        _check_range('controller.rate_hz', self.rate_hz, 0.0, 1e6, lo_open=True)
        period_ns = 1e9 / self.rate_hz
        if abs(period_ns - round(period_ns)) > 1e-6:
            raise ConfigError(
                f'controller.rate_hz = {self.rate_hz!r} gives a period of {period_ns!r} ns; '
                'the control period must be a whole number of nanoseconds (e.g. 1000, 2000, 500)')
        _check_choice('controller.initial_state', self.initial_state, INITIAL_STATES)
        if not isinstance(self.model_knows_payload, bool):
            raise ConfigError(
                f'controller.model_knows_payload must be true or false, got '
                f'{self.model_knows_payload!r}')
        _check_range('controller.model_payload', self.model_payload, 0.0)

    @property
    def period_ns(self):
        """Control period [ns]."""
        return round(1e9 / self.rate_hz)


@dataclass(frozen=True)
class PlantSpec:
    """How the plant integrates one control period."""

    substeps: int = 1  # RK4 steps per control period [-]
    runaway_angle: float = 100.0  # |angle| beyond which a trial counts as diverged [rad]
    runaway_speed: float = 1000.0  # |angular speed| beyond which it counts as diverged [rad/s]

    def __post_init__(self):
        if isinstance(self.substeps, bool) or not isinstance(self.substeps, int):
            raise ConfigError(f'plant.substeps must be an integer, got {self.substeps!r}')
        _check_range('plant.substeps', self.substeps, 1, 100000)
        _check_range('plant.runaway_angle', self.runaway_angle, 0.0, lo_open=True)
        _check_range('plant.runaway_speed', self.runaway_speed, 0.0, lo_open=True)


@dataclass(frozen=True)
class StudySpec:
    """The DLCC study: constraints and the payload search."""

    name: str = 'paper'  # study name: recordings go to bags/<name>/
    methods: tuple = METHODS  # controllers to study
    r_p: float = 0.0079  # allowed tip deviation from the desired point, R_p [m]
    tolerance: float = 0.005  # bisection tolerance on the payload [kg]
    payload_step: float = 0.25  # payload increment of the increasing phase [kg]
    max_payload: float = 20.0  # the search stops here if nothing failed [kg]
    probe_steps: int = 2  # steps tried above the first failure to detect non-monotonicity
    m_ref: float = 1.0  # reference mass of the coefficient method (eqs. 12–15) [kg]

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.replace('_', '').replace(
                '-', '').isalnum():
            raise ConfigError(
                f'study.name = {self.name!r} must be letters, digits, "-" or "_" (a folder name)')
        object.__setattr__(self, 'methods', tuple(self.methods))
        if not self.methods:
            raise ConfigError('study.methods is empty')
        for i, method in enumerate(self.methods):
            _check_choice(f'study.methods[{i}]', method, METHODS)
        _check_range('study.r_p', self.r_p, 0.0, lo_open=True)
        _check_range('study.tolerance', self.tolerance, 0.0, lo_open=True)
        _check_range('study.payload_step', self.payload_step, self.tolerance, lo_open=True)
        _check_range('study.max_payload', self.max_payload, self.payload_step)
        if isinstance(self.probe_steps, bool) or not isinstance(self.probe_steps, int):
            raise ConfigError(f'study.probe_steps must be an integer, got {self.probe_steps!r}')
        _check_range('study.probe_steps', self.probe_steps, 0, 100)
        _check_range('study.m_ref', self.m_ref, 0.0, lo_open=True)


@dataclass(frozen=True)
class Config:
    """Everything one DLCC study needs; `config/paper.yaml` is the default."""

    robot: Robot
    motor: Motor
    path: PathSpec
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    plant: PlantSpec = field(default_factory=PlantSpec)
    study: StudySpec = field(default_factory=StudySpec)

    def to_dict(self):
        """Plain nested dict (lists for tuples), as in the YAML file."""
        def plain(value):
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            if isinstance(value, (tuple, list)):
                return [plain(v) for v in value]
            return value
        return plain(asdict(self))


SECTIONS = {'robot': Robot, 'motor': Motor, 'path': PathSpec, 'controller': ControllerSpec,
            'plant': PlantSpec, 'study': StudySpec}
REQUIRED_SECTIONS = ('robot', 'motor', 'path')


def _build(section, cls, values):
    if not isinstance(values, dict):
        raise ConfigError(f'{section} must be a mapping, got {values!r}')
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(
            f'unknown key(s) {", ".join(f"{section}.{k}" for k in unknown)}; '
            f'known: {", ".join(sorted(known))}')
    try:
        return cls(**values)
    except TypeError as error:
        missing = sorted(
            f.name for f in fields(cls)
            if f.name not in values and f.default is MISSING and f.default_factory is MISSING)
        raise ConfigError(
            f'{section}: missing key(s) {", ".join(f"{section}.{k}" for k in missing)}') from error


def config_from_dict(data):
    """Build a Config from nested dicts (the `ros__parameters` block of the YAML file)."""
    if not isinstance(data, dict):
        raise ConfigError(f'the configuration must be a mapping, got {data!r}')
    data = {k: v for k, v in data.items() if k != 'use_sim_time'}
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ConfigError(f'unknown section(s) {", ".join(unknown)}; known: {", ".join(SECTIONS)}')
    for section in REQUIRED_SECTIONS:
        if section not in data:
            raise ConfigError(f'the configuration has no {section} section')
    return Config(**{name: _build(name, SECTIONS[name], data.get(name, {}))
                     for name in SECTIONS})


def load_config(path):
    """Load and validate a Config from a ROS 2 parameters YAML file."""
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f'{path}: not valid YAML: {error}') from error
    if not isinstance(document, dict) or '/**' not in document:
        raise ConfigError(f"{path}: expected a ROS 2 parameters file with a '/**' node section")
    params = document['/**'].get('ros__parameters') if isinstance(document['/**'], dict) else None
    if params is None:
        raise ConfigError(f"{path}: '/**' has no ros__parameters")
    try:
        return config_from_dict(params)
    except ConfigError as error:
        raise ConfigError(f'{path}: {error}') from error
