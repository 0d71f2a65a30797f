"""Validated, frozen parameter sets of fjr, loaded from the one YAML file that drives every node.

The file is a ROS 2 parameters file (`/**: ros__parameters: {...}`) so that
`ros2 run fjr <node> --ros-args --params-file config/paper.yaml` reads it as it is; nested keys
become dotted ROS parameter names (`robot.l1`). SI units and radians everywhere.

Each field carries its description (with unit) and allowed range as metadata: `__post_init__`
validates from it, and the nodes declare their ROS parameters from it (fjr_sim.node).
"""

from dataclasses import MISSING, asdict, dataclass, field, fields
import math
from pathlib import Path

import yaml


class ConfigError(ValueError):
    """A configuration value is missing, of the wrong type or outside its allowed range."""


def range_text(lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """An interval as text, e.g. '(0, inf)'."""
    return f'{"(" if lo_open else "["}{lo:g}, {hi:g}{")" if hi_open else "]"}'


def check_range(name, value, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """Raise ConfigError unless `value` is a finite number in the interval from `lo` to `hi`."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f'{name} must be a number, got {value!r}')
    if not math.isfinite(value):
        raise ConfigError(f'{name} must be finite, got {value!r}')
    below = value <= lo if lo_open else value < lo
    above = value >= hi if hi_open else value > hi
    if below or above:
        raise ConfigError(f'{name} = {value!r} is outside the allowed range '
                          f'{range_text(lo, hi, lo_open, hi_open)}')


def number(doc, default=MISSING, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False,
           integer=False):
    """A numeric field with its description (unit in brackets) and allowed range."""
    meta = {'doc': doc, 'kind': 'int' if integer else 'float',
            'range': (lo, hi, lo_open, hi_open)}
    return field(default=default, metadata=meta)


def choice(doc, default, choices):
    """A string field that takes one of `choices`."""
    return field(default=default, metadata={'doc': doc, 'kind': 'str', 'choices': choices})


def flag(doc, default):
    """A boolean field."""
    return field(default=default, metadata={'doc': doc, 'kind': 'bool'})


def numbers(doc, default=MISSING, choices=None, min_length=0):
    """A tuple-of-numbers field (or of strings from `choices`)."""
    kind = 'str_list' if choices else 'float_list'
    return field(default=default, metadata={'doc': doc, 'kind': kind, 'choices': choices,
                                            'min_length': min_length})


def text(doc, default):
    """A free string field (validated by its class)."""
    return field(default=default, metadata={'doc': doc, 'kind': 'str'})


def field_description(f):
    """The field's description with its allowed values, as shown on its ROS parameter."""
    meta = f.metadata
    if meta.get('range'):
        return f'{meta["doc"]}, range {range_text(*meta["range"])}'
    if meta.get('choices'):
        return f'{meta["doc"]}, one of: {", ".join(meta["choices"])}'
    return meta['doc']


def _validate_fields(obj, section):
    for f in fields(obj):
        name, value, meta = f'{section}.{f.name}', getattr(obj, f.name), f.metadata
        kind = meta['kind']
        if kind in ('float', 'int'):
            if kind == 'int' and (isinstance(value, bool) or not isinstance(value, int)):
                raise ConfigError(f'{name} must be an integer, got {value!r}')
            check_range(name, value, *meta['range'])
            if kind == 'float':
                object.__setattr__(obj, f.name, float(value))
        elif kind == 'bool':
            if not isinstance(value, bool):
                raise ConfigError(f'{name} must be true or false, got {value!r}')
        elif kind == 'str':
            if meta.get('choices') and value not in meta['choices']:
                raise ConfigError(
                    f'{name} = {value!r} is not one of {", ".join(map(repr, meta["choices"]))}')
            if not isinstance(value, str):
                raise ConfigError(f'{name} must be a string, got {value!r}')
        else:
            if isinstance(value, (str, bytes)) or not isinstance(value, (list, tuple)):
                raise ConfigError(f'{name} must be a list, got {value!r}')
            if len(value) < meta['min_length']:
                raise ConfigError(f'{name} needs at least {meta["min_length"]} value(s)')
            for i, item in enumerate(value):
                if kind == 'float_list':
                    check_range(f'{name}[{i}]', item)
                elif item not in meta['choices']:
                    raise ConfigError(f'{name}[{i}] = {item!r} is not one of '
                                      f'{", ".join(map(repr, meta["choices"]))}')
            object.__setattr__(obj, f.name, tuple(
                float(v) for v in value) if kind == 'float_list' else tuple(value))


POSITIVE = {'lo': 0.0, 'lo_open': True}
NON_NEGATIVE = {'lo': 0.0}


@dataclass(frozen=True)
class Robot:
    """Two-link planar arm with elastic joints (Spong's reduced model), horizontal plane."""

    l1: float = number('link 1 length [m]', **POSITIVE)
    l2: float = number('link 2 length [m]', **POSITIVE)
    m1: float = number('link 1 mass [kg]', **NON_NEGATIVE)
    m2: float = number('link 2 mass [kg]', **NON_NEGATIVE)
    lc1: float = number('joint 1 to link 1 centre of mass, at most l1 [m]', **NON_NEGATIVE)
    lc2: float = number('joint 2 to link 2 centre of mass, at most l2 [m]', **NON_NEGATIVE)
    I1: float = number('link 1 inertia about its centre of mass [kg·m²]', **NON_NEGATIVE)
    I2: float = number('link 2 inertia about its centre of mass [kg·m²]', **NON_NEGATIVE)
    m_ee: float = number('end-effector point mass at the tip, without payload [kg]',
                         **NON_NEGATIVE)
    Jr: float = number('rotor inertia reflected to the link side, both joints [kg·m²]',
                       **POSITIVE)
    K: float = number('joint stiffness, both joints [N·m/rad]', **POSITIVE)
    payload_gyration: float = number(
        "payload's radius of gyration about the tip: its inertia is payload·ρ² [m]", 0.0,
        **NON_NEGATIVE)

    def __post_init__(self):
        _validate_fields(self, 'robot')
        check_range('robot.lc1', self.lc1, 0.0, self.l1)
        check_range('robot.lc2', self.lc2, 0.0, self.l2)


# The Robot fields in which the true plant may differ from the controller's model.
UNCERTAIN = ('K', 'Jr', 'm1', 'm2', 'lc1', 'lc2', 'I1', 'I2')


def _relative_error(name):
    return number(f"true {name} over the model's, minus 1 [-]", 0.0, -1.0, lo_open=True)


def _half_width(name):
    return number(f'half-width of the uniform draw of the relative error of {name} [-]', 0.0,
                  0.0, 1.0, hi_open=True)


@dataclass(frozen=True)
class PlantError:
    """The true plant's relative errors against the model `robot`: true K = (1 + K)·robot.K."""

    K: float = _relative_error('K')
    Jr: float = _relative_error('Jr')
    m1: float = _relative_error('m1')
    m2: float = _relative_error('m2')
    lc1: float = _relative_error('lc1')
    lc2: float = _relative_error('lc2')
    I1: float = _relative_error('I1')
    I2: float = _relative_error('I2')

    def __post_init__(self):
        _validate_fields(self, 'plant_error')

    @property
    def exact(self):
        """The true plant is the model."""
        return all(getattr(self, name) == 0.0 for name in UNCERTAIN)


SEED = {'lo': 0, 'hi': 2 ** 63 - 1, 'integer': True}


@dataclass(frozen=True)
class Sensing:
    """What the plant's sensors give the controller: delayed, noisy, quantized states."""

    delay_steps: int = number('control periods between a measurement and its use [-]', 0, 0,
                              1_000_000, integer=True)
    position_noise: float = number('standard deviation of the angle noise, links and rotors '
                                   '[rad]', 0.0, **NON_NEGATIVE)
    velocity_noise: float = number('standard deviation of the speed noise, links and rotors '
                                   '[rad/s]', 0.0, **NON_NEGATIVE)
    encoder_resolution: float = number('measured angles are rounded to this step; 0: not '
                                       'quantized [rad]', 0.0, **NON_NEGATIVE)
    seed: int = number('seed of the noise stream [-]', 0, **SEED)

    def __post_init__(self):
        _validate_fields(self, 'sensing')

    @property
    def exact(self):
        """The controller sees the true state at once."""
        return (self.delay_steps == 0 and self.position_noise == 0.0
                and self.velocity_noise == 0.0 and self.encoder_resolution == 0.0)


@dataclass(frozen=True)
class Robust:
    """Monte Carlo over true plants and noise streams: the robust DLCC is the worst draw's."""

    draws: int = number('number of drawn true plants; 0: no robust study [-]', 0, 0, 1_000_000,
                        integer=True)
    seed: int = number('seed of the draws [-]', 0, **SEED)
    K: float = _half_width('K')
    Jr: float = _half_width('Jr')
    m1: float = _half_width('m1')
    m2: float = _half_width('m2')
    lc1: float = _half_width('lc1')
    lc2: float = _half_width('lc2')
    I1: float = _half_width('I1')
    I2: float = _half_width('I2')

    def __post_init__(self):
        _validate_fields(self, 'robust')


@dataclass(frozen=True)
class Motor:
    """DC motor torque–speed line (paper eq. 9), the same motor at both joints."""

    tau_stall: float = number('stall torque [N·m]', **POSITIVE)
    w_noload: float = number('no-load speed [rad/s]', **POSITIVE)

    def __post_init__(self):
        _validate_fields(self, 'motor')


ELBOWS = ('positive', 'negative')


@dataclass(frozen=True)
class PathSpec:
    """Desired tip path: polynomial coefficients per axis, ascending powers of t."""

    x: tuple = numbers('x_d(t) coefficients, ascending powers of t [m, m/s, m/s², …]',
                       min_length=1)
    y: tuple = numbers('y_d(t) coefficients, ascending powers of t [m, m/s, m/s², …]',
                       min_length=1)
    duration: float = number('path duration T, t in [0, T] [s]', **POSITIVE)
    elbow: str = choice('sign of the elbow angle q2 along the path', 'positive', ELBOWS)
    singularity_margin: float = number('smallest |sin q2| allowed along the path [-]', 0.05,
                                       0.0, 1.0, hi_open=True)

    def __post_init__(self):
        _validate_fields(self, 'path')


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

    def __post_init__(self):
        _validate_fields(self, 'controller')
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


@dataclass(frozen=True)
class PlantSpec:
    """How the plant integrates one control period, and when a trial counts as diverged."""

    substeps: int = number('RK4 steps per control period [-]', 1, 1, 100000, integer=True)
    runaway_angle: float = number('|angle| beyond which a trial counts as diverged [rad]',
                                  100.0, **POSITIVE)
    runaway_speed: float = number('|angular speed| beyond which a trial counts as diverged '
                                  '[rad/s]', 1000.0, **POSITIVE)

    def __post_init__(self):
        _validate_fields(self, 'plant')


@dataclass(frozen=True)
class StudySpec:
    """The DLCC study: constraints and the payload search."""

    name: str = text('study name; recordings go to bags/<name>/', 'paper')
    methods: tuple = numbers('controllers to study', METHODS, choices=METHODS, min_length=1)
    r_p: float = number('allowed tip deviation from the desired point R_p [m]', 0.0079,
                        **POSITIVE)
    tolerance: float = number('bisection tolerance on the payload [kg]', 0.005, **POSITIVE)
    payload_step: float = number('payload increment before the first failure, at least the '
                                 'tolerance [kg]', 0.25, **POSITIVE)
    max_payload: float = number('the search stops here, at least payload_step [kg]', 20.0,
                                **POSITIVE)
    probe_steps: int = number('steps tried above the first failure to detect non-monotonic '
                              'feasibility [-]', 2, 0, 100, integer=True)
    m_ref: float = number('reference mass of the coefficient method, eqs. 12-15 [kg]', 1.0,
                          **POSITIVE)

    def __post_init__(self):
        _validate_fields(self, 'study')
        repeated = sorted({m for m in self.methods if self.methods.count(m) > 1})
        if repeated:
            raise ConfigError(f'study.methods lists {", ".join(repeated)} more than once')
        if not self.name or not self.name.replace('_', '').replace('-', '').isalnum():
            raise ConfigError(
                f'study.name = {self.name!r} must be letters, digits, "-" or "_" (a folder name)')
        check_range('study.payload_step', self.payload_step, self.tolerance)
        check_range('study.max_payload', self.max_payload, self.payload_step)


@dataclass(frozen=True)
class Config:
    """Everything one DLCC study needs; `config/paper.yaml` is the default."""

    robot: Robot
    motor: Motor
    path: PathSpec
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    plant: PlantSpec = field(default_factory=PlantSpec)
    study: StudySpec = field(default_factory=StudySpec)
    plant_error: PlantError = field(default_factory=PlantError)
    sensing: Sensing = field(default_factory=Sensing)
    robust: Robust = field(default_factory=Robust)

    def __post_init__(self):
        check_truth(self.robot, self.plant_error, self.robust)

    def to_dict(self):
        """Plain nested dict (lists for tuples), as in the YAML file."""
        def plain(value):
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            if isinstance(value, (tuple, list)):
                return [plain(v) for v in value]
            return value
        return plain(asdict(self))


def check_truth(robot, plant_error, robust):
    """Refuse errors and half-widths that could make a true parameter impossible.

    Every drawn relative error lies in plant_error ± robust: 1 + that must stay positive (a
    stiffness, inertia or mass that keeps its sign) and a true centre of mass within its link.
    """
    for name in UNCERTAIN:
        centre, half = getattr(plant_error, name), getattr(robust, name)
        if 1.0 + centre - half <= 0.0:
            raise ConfigError(
                f'plant_error.{name} = {centre:g} with robust.{name} = {half:g} allows a true '
                f'{name} of {1.0 + centre - half:g}·robot.{name}: robust.{name} must be below '
                f'1 + plant_error.{name} = {1.0 + centre:g}')
    for name, length in (('lc1', robot.l1), ('lc2', robot.l2)):
        largest = (1.0 + getattr(plant_error, name) + getattr(robust, name)) * getattr(robot, name)
        if largest > length:
            raise ConfigError(
                f'plant_error.{name} and robust.{name} allow a true {name} of {largest:g} m, '
                f'beyond the link length {length:g} m')


SECTIONS = {'robot': Robot, 'motor': Motor, 'path': PathSpec, 'controller': ControllerSpec,
            'plant': PlantSpec, 'study': StudySpec, 'plant_error': PlantError,
            'sensing': Sensing, 'robust': Robust}
REQUIRED_SECTIONS = ('robot', 'motor', 'path')


def build_section(section, values):
    """The dataclass of `section` from a mapping of its fields; unknown or missing keys refused."""
    cls = SECTIONS[section]
    if not isinstance(values, dict):
        raise ConfigError(f'{section} must be a mapping, got {values!r}')
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(
            f'unknown key(s) {", ".join(f"{section}.{k}" for k in unknown)}; '
            f'known: {", ".join(sorted(known))}')
    missing = [f'{section}.{f.name}' for f in fields(cls)
               if f.name not in values and f.default is MISSING and f.default_factory is MISSING]
    if missing:
        raise ConfigError(f'missing key(s) {", ".join(missing)}')
    return cls(**values)


def config_from_dict(data):
    """Build a Config from nested dicts (the `ros__parameters` block of the YAML file)."""
    if not isinstance(data, dict):
        raise ConfigError(f'the configuration must be a mapping, got {data!r}')
    # Top-level scalars (use_sim_time, a node's payload, …) are node settings, not sections.
    data = {k: v for k, v in data.items() if isinstance(v, dict)}
    unknown = sorted(set(data) - set(SECTIONS))
    if unknown:
        raise ConfigError(f'unknown section(s) {", ".join(unknown)}; known: {", ".join(SECTIONS)}')
    for section in REQUIRED_SECTIONS:
        if section not in data:
            raise ConfigError(f'the configuration has no {section} section')
    return Config(**{name: build_section(name, data.get(name, {})) for name in SECTIONS})


def default_config_path():
    """config/paper.yaml: installed under share/fjr/config, else beside the source tree."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            return Path(get_package_share_directory('fjr')) / 'config' / 'paper.yaml'
        except (PackageNotFoundError, OSError):
            pass
    except ImportError:
        pass
    return Path(__file__).resolve().parent.parent / 'config' / 'paper.yaml'


def _merge(base, overlay):
    """`base` with `overlay` on top: mappings merge key by key, anything else is replaced."""
    merged = dict(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _parameters(path):
    path = Path(path)
    try:
        document = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ConfigError(f'{path}: not valid YAML: {error}') from error
    if not isinstance(document, dict) or not isinstance(document.get('/**'), dict):
        raise ConfigError(f"{path}: expected a ROS 2 parameters file with a '/**' node section")
    params = document['/**'].get('ros__parameters')
    if not isinstance(params, dict):
        raise ConfigError(f"{path}: '/**' has no ros__parameters mapping")
    return params


def load_config(path, *overlays):
    """Load and validate a Config from a ROS 2 parameters YAML file.

    Each of `overlays` (more parameters files) overrides the keys it sets, as a later
    `--params-file` does for a ROS 2 node.
    """
    params = _parameters(path)
    for overlay in overlays:
        params = _merge(params, _parameters(overlay))
    try:
        return config_from_dict(params)
    except ConfigError as error:
        names = ' + '.join(str(p) for p in (path, *overlays))
        raise ConfigError(f'{names}: {error}') from error
