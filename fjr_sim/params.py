"""The configuration of fjr, loaded from the one YAML file that drives every node and tool.

The file is a ROS 2 parameters file (`/**: ros__parameters: {...}`) so that
`ros2 run fjr <node> --ros-args --params-file config/paper.yaml` reads it as it is; nested keys
become dotted ROS parameter names (`robot.l1`). SI units and radians everywhere.

This module holds the sections of the arm, its motors, path, integration, truth and sensing, and
assembles them with the controller's (fjr_sim.controller_spec), the study's (fjr_sim.study_spec)
and the task's (fjr_sim.task_spec) into one Config; the fields' schema is fjr_sim.schema. Every
section is pure schema, so the configuration is the lowest layer: the laws, trials and studies
that read it live above (test/test_layers.py).
"""

from dataclasses import MISSING, asdict, dataclass, field, fields, replace
import itertools
from pathlib import Path

import yaml

from fjr_sim.clock import sample_count
from fjr_sim.controller_spec import ControllerSpec
from fjr_sim.coordinates import COORDINATES
from fjr_sim.limits import MAX_CONFIG_BYTES, MAX_SAMPLES, InputFileError, read_bounded_text
from fjr_sim.params_yaml import load_yaml
from fjr_sim.schema import (
    NON_NEGATIVE,
    POSITIVE,
    ConfigError,
    check_range,
    choice,
    joint_values,
    number,
    numbers,
    optional,
    per_axis,
    per_joint,
    text,
    validate_fields,
)
from fjr_sim.study_spec import StudySpec
from fjr_sim.task_spec import TaskSpec

PLANAR_KEYS = ('l1', 'l2', 'm1', 'm2', 'lc1', 'lc2', 'I1', 'I2', 'm_ee')


@dataclass(frozen=True)
class Robot:
    """The arm: a URDF (any serial revolute chain) or the planar two-link arm's parameters.

    With `urdf` the chain, masses and inertias come from the file; without it, l1 … m_ee
    describe the paper's planar two-link arm (horizontal plane). K and Jr are per joint.
    """

    Jr: object = per_joint('rotor inertia reflected to the link side, per joint [kg·m²]',
                           **POSITIVE)
    K: object = per_joint('joint stiffness, per joint [N·m/rad]', **POSITIVE)
    urdf: str = text('URDF of the arm, relative to the config file; empty: the planar arm of '
                     'l1 … m_ee', '')
    tip_frame: str = text('URDF frame that follows the path and carries the payload', 'tip')
    gravity: tuple = numbers('gravity in the base frame [m/s²]', (0.0, 0.0, 0.0), min_length=3)
    l1: float = optional('planar arm: link 1 length [m]', **POSITIVE)
    l2: float = optional('planar arm: link 2 length [m]', **POSITIVE)
    m1: float = optional('planar arm: link 1 mass [kg]', **NON_NEGATIVE)
    m2: float = optional('planar arm: link 2 mass [kg]', **NON_NEGATIVE)
    lc1: float = optional('planar arm: joint 1 to link 1 centre of mass, at most l1 [m]',
                          **NON_NEGATIVE)
    lc2: float = optional('planar arm: joint 2 to link 2 centre of mass, at most l2 [m]',
                          **NON_NEGATIVE)
    I1: float = optional('planar arm: link 1 inertia about its centre of mass [kg·m²]',
                         **NON_NEGATIVE)
    I2: float = optional('planar arm: link 2 inertia about its centre of mass [kg·m²]',
                         **NON_NEGATIVE)
    m_ee: float = optional('planar arm: end-effector point mass at the tip, without payload '
                           '[kg]', **NON_NEGATIVE)
    payload_com: tuple = numbers("payload's centre of mass in tip_frame (x, y, z) [m]",
                                 (0.0, 0.0, 0.0), min_length=3)
    payload_gyration: object = per_axis(
        "payload's radii of gyration about its centre of mass along tip_frame's x, y, z axes, "
        'one for all three or three: its inertia there is payload·diag(r²) [m]', 0.0,
        **NON_NEGATIVE)

    def __post_init__(self):
        validate_fields(self, 'robot')
        for name in ('gravity', 'payload_com'):
            if len(getattr(self, name)) != 3:
                raise ConfigError(f'robot.{name} needs 3 values (x, y, z), got '
                                  f'{len(getattr(self, name))}')
        if isinstance(self.payload_gyration, tuple) and len(self.payload_gyration) != 3:
            raise ConfigError(f'robot.payload_gyration has {len(self.payload_gyration)} values; '
                              'give one radius for all three axes, or three (x, y, z) [m]')
        given = [k for k in PLANAR_KEYS if getattr(self, k) is not None]
        if self.urdf:
            if given:
                raise ConfigError(
                    f'robot.{given[0]} is set together with robot.urdf: a URDF arm takes its '
                    f'links from the file (leave out {", ".join("robot." + k for k in given)})')
            return
        missing = [k for k in PLANAR_KEYS if getattr(self, k) is None and k != 'm_ee']
        if missing:
            raise ConfigError(f'missing key(s) {", ".join("robot." + k for k in missing)} '
                              '(or give robot.urdf)')
        if self.m_ee is None:
            object.__setattr__(self, 'm_ee', 0.0)
        check_range('robot.lc1', self.lc1, 0.0, self.l1)
        check_range('robot.lc2', self.lc2, 0.0, self.l2)

    @property
    def planar(self):
        """The paper's planar two-link arm, described by l1 … m_ee."""
        return not self.urdf


# The parameters in which the true plant may differ from the controller's model: K and Jr per
# joint, and per link its mass, centre-of-mass offset and inertia about the centre of mass.
UNCERTAIN = ('K', 'Jr', 'mass', 'com', 'inertia')
PER_LINK = ('mass', 'com', 'inertia')


def _relative_error(name):
    return per_joint(f"true {name} over the model's, minus 1, per joint or one for all [-]", 0.0,
                     -1.0, lo_open=True)


def _half_width(name):
    return number(f'half-width of the uniform draw of the relative error of {name} [-]', 0.0,
                  0.0, 1.0, hi_open=True)


@dataclass(frozen=True)
class PlantError:
    """The true plant's relative errors against the model `robot`: true K = (1 + K)·robot.K.

    mass, com and inertia scale link i's mass, its centre-of-mass offset and its inertia about
    the centre of mass (for the planar arm: m_i, lc_i and I_i).
    """

    K: object = _relative_error('K')
    Jr: object = _relative_error('Jr')
    mass: object = _relative_error('link mass')
    com: object = _relative_error('centre-of-mass offset')
    inertia: object = _relative_error('link inertia')

    def __post_init__(self):
        validate_fields(self, 'plant_error')

    @property
    def exact(self):
        """The true plant is the model."""
        return all(v == 0.0 for name in UNCERTAIN for v in _values(getattr(self, name)))

    def scales(self, name, n):
        """1 + error of `name` for each of n joints."""
        return tuple(1.0 + e for e in joint_values(f'plant_error.{name}', getattr(self, name), n))


def _values(value):
    return value if isinstance(value, tuple) else (value,)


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
        validate_fields(self, 'sensing')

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
    K: float = _half_width('K (one draw for every joint)')
    Jr: float = _half_width('Jr (one draw for every joint)')
    mass: float = _half_width('link mass (one draw per link)')
    com: float = _half_width('centre-of-mass offset (one draw per link)')
    inertia: float = _half_width('link inertia (one draw per link)')

    def __post_init__(self):
        validate_fields(self, 'robust')


@dataclass(frozen=True)
class Motor:
    """DC motor torque–speed lines (paper eq. 9), per joint or one motor for all."""

    tau_stall: object = per_joint('stall torque, per joint [N·m]', **POSITIVE)
    w_noload: object = per_joint('no-load speed, per joint [rad/s]', **POSITIVE)

    def __post_init__(self):
        validate_fields(self, 'motor')


ELBOWS = ('positive', 'negative')
PATH_TYPES = ('cartesian', 'joint', 'bspline')


def _coordinate(name, unit):
    return numbers(f'cartesian: {name}(t), coefficients in ascending powers of t; given: '
                   f'constrained [{unit}, {unit}/s, …]', ())


@dataclass(frozen=True)
class PathSpec:
    """Desired path: the tip frame's pose (cartesian) or joint polynomials (joint).

    cartesian: the coordinates given among x, y, z (tip_frame's origin in the base frame [m])
    and roll, pitch, yaw (its fixed-axis angles [rad], COORDINATES) are the ones constrained,
    each a polynomial in ascending powers of t, or all of them as timed `waypoints`. A planar
    two-joint arm following the polynomials x and y alone takes its joints from the analytic
    inverse (branch: `elbow`); any other arm or task, from numerical inverse kinematics started
    at `seed_q` (fjr_sim.ik; an arm with more joints than coordinates takes the joint angles
    nearest to seed_q). joint: one polynomial per joint, `q`.
    """

    duration: float = number('path duration T, t in [0, T] [s]', **POSITIVE)
    type: str = choice("cartesian: the tip frame's pose (x, y, z, roll, pitch, yaw: those "
                       'given); joint: q_i(t); bspline: q_i(t) as B-splines on path.knots',
                       'cartesian', PATH_TYPES)
    x: tuple = _coordinate('x_d', 'm')
    y: tuple = _coordinate('y_d', 'm')
    z: tuple = _coordinate('z_d', 'm')
    roll: tuple = _coordinate('roll_d (about the base x axis, applied first)', 'rad')
    pitch: tuple = _coordinate('pitch_d (about the base y axis)', 'rad')
    yaw: tuple = _coordinate('yaw_d (about the base z axis, applied last)', 'rad')
    waypoints: tuple = field(default=(), metadata={
        'doc': 'cartesian, instead of polynomials: t, the waypoint times [s] increasing from 0 '
               'to path.duration, and the values of each constrained coordinate there [m, '
               'rad]; interpolated by a spline of degree 9 at rest at both ends',
        'kind': 'joint_polynomials',
        'mapping': f'names ({", ".join(("t", *COORDINATES))}) to lists of numbers'})
    seed_q: tuple = numbers('cartesian: joint angles near the start, in chain order, that '
                            'choose the inverse-kinematics branch; needed unless x and y alone '
                            'on a planar two-joint arm [rad]', ())
    q: tuple = field(default=(), metadata={
        'doc': 'joint: per URDF joint name, q_d(t) coefficients, ascending powers of t '
               '[rad, rad/s, …]; bspline: its B-spline coefficients [rad]',
        'kind': 'joint_polynomials'})
    knots: tuple = numbers('bspline: knot vector, non-decreasing, covering [0, duration]; '
                           'degree = len(knots) − len(q.<joint>) − 1, at least 5 [s]', ())
    elbow: str = choice('cartesian, x and y alone on a planar two-joint arm: sign of the elbow '
                        'angle q2 along the path', 'positive', ELBOWS)
    singularity_margin: float = number(
        'cartesian: the path is refused where |sin q2| (analytic planar two-joint path), or '
        'the smallest singular value of the constrained Jacobian with its position rows over '
        "the arm's reach, or |cos pitch| (roll or yaw constrained) is not above this [-]",
        0.05, 0.0, 1.0, hi_open=True)
    max_samples: int = number('most control samples in a trial, path.duration × '
                              'controller.rate_hz; a longer path is refused before any work '
                              '(raise it for a longer trial: ~0.6 kB of memory per sample) [-]',
                              MAX_SAMPLES, 1, 2 ** 63 - 1, integer=True)

    def __post_init__(self):
        validate_fields(self, 'path')
        polynomials = tuple(c for c in COORDINATES if getattr(self, c))
        if self.type in ('joint', 'bspline'):
            given = [*polynomials, *(['waypoints'] if self.waypoints else []),
                     *(['seed_q'] if self.seed_q else [])]
            if given:
                raise ConfigError(f'path.{given[0]} is for path.type = cartesian (this path is '
                                  f'{self.type})')
            if not self.q:
                raise ConfigError(f'path.q is needed for path.type = {self.type}: per joint '
                                  'name, its coefficients')
            check_bspline(self)
            return
        check_bspline(self)
        if self.q:
            raise ConfigError('path.q is for path.type = joint (this path is cartesian)')
        if self.waypoints:
            if polynomials:
                raise ConfigError(f'path.{polynomials[0]} and path.waypoints are both given: '
                                  'a cartesian path is polynomials or waypoints')
            check_waypoints(dict(self.waypoints), self.duration)
        elif not polynomials:
            raise ConfigError('path.type = cartesian needs the coordinates it constrains: any '
                              'of the polynomials path.x, path.y, path.z, path.roll, '
                              'path.pitch, path.yaw, or path.waypoints')
        if not self.seed_q and not self.analytic_planar:
            given = ', '.join(f'path.{c}' for c in self.coordinates)
            raise ConfigError(
                f'path.seed_q is needed for a cartesian path of {given}'
                f'{" (waypoints)" if self.waypoints else ""}: joint angles near its start, '
                'which choose the inverse-kinematics branch (only polynomials path.x and '
                'path.y alone, on a planar two-joint arm, take path.elbow instead)')

    @property
    def coordinates(self):
        """The constrained coordinates of a cartesian path, in COORDINATES order."""
        given = dict(self.waypoints) if self.waypoints else {
            c: getattr(self, c) for c in COORDINATES if getattr(self, c)}
        return tuple(c for c in COORDINATES if c in given)

    @property
    def analytic_planar(self):
        """Polynomials x and y alone, no seed_q: the analytic inverse of a planar two-joint arm."""
        return (self.type == 'cartesian' and not self.waypoints and not self.seed_q
                and self.coordinates == ('x', 'y'))

    def time_scaled(self, duration):
        """The same geometry run in `duration` [s]: every coordinate at t·T0/T."""
        scale = self.duration / duration
        if self.type == 'bspline':  # its knots carry the time; the end knots land on T exactly
            return replace(self, duration=float(duration), knots=tuple(
                float(duration) if k == self.duration else k / scale for k in self.knots))

        def scaled(coefficients):
            return tuple(c * scale ** i for i, c in enumerate(coefficients))

        waypoints = tuple((k, tuple(t / scale for t in v) if k == 't' else v)
                          for k, v in self.waypoints)
        times = dict(waypoints).get('t')
        if times:  # the last waypoint is the end of the path, exactly
            waypoints = tuple((k, (*v[:-1], float(duration)) if k == 't' else v)
                              for k, v in waypoints)
        return replace(self, duration=float(duration), waypoints=waypoints,
                       q=tuple((joint, scaled(c)) for joint, c in self.q),
                       **{c: scaled(getattr(self, c)) for c in COORDINATES})

    def joint_coefficients(self, joints):
        """path.q's coefficients in the order of `joints`; ConfigError if they do not match."""
        given = dict(self.q)
        if set(given) != set(joints):
            raise ConfigError(
                f'path.q names {", ".join(sorted(given))}; the arm\'s joints are '
                f'{", ".join(joints)} (give one polynomial per joint)')
        return tuple(given[j] for j in joints)


BSPLINE_MIN_DEGREE = 5  # q⁗, which link_fl needs, is then continuous


def check_bspline(spec):
    """Refuse knots on a path that is not a bspline, and a bspline that is not a joint path."""
    if spec.type != 'bspline':
        if spec.knots:
            raise ConfigError(f'path.knots is for path.type = bspline (this path is {spec.type})')
        return
    lengths = {len(c) for _, c in spec.q}
    if len(lengths) != 1:
        raise ConfigError('path.q: every joint of a bspline path needs as many coefficients '
                          f'(found {sorted(lengths)})')
    knots = spec.knots
    if any(b < a for a, b in itertools.pairwise(knots)):
        raise ConfigError('path.knots must be non-decreasing')
    degree = len(knots) - lengths.pop() - 1
    if degree < BSPLINE_MIN_DEGREE:
        raise ConfigError(
            f'path.knots has {len(knots)} values for {len(knots) - degree - 1} coefficients '
            f'per joint: degree {degree}, below {BSPLINE_MIN_DEGREE} (the 4th derivative link_fl '
            'needs would not be continuous)')
    if not knots[degree] <= 0.0 < spec.duration <= knots[-degree - 1]:
        raise ConfigError(
            f'path.knots span [{knots[degree]:g}, {knots[-degree - 1]:g}] s, which does not '
            f'cover the path [0, {spec.duration:g}] s')


def check_waypoints(points, duration):
    """Refuse path.waypoints that are not timed tool poses from 0 to `duration` [s]."""
    if 't' not in points:
        raise ConfigError('path.waypoints needs t: the waypoint times [s], increasing from 0 '
                          'to path.duration')
    unknown = [k for k in points if k != 't' and k not in COORDINATES]
    if unknown:
        raise ConfigError(f'path.waypoints.{unknown[0]} is not a coordinate; known: t, '
                          f'{", ".join(COORDINATES)}')
    times = points['t']
    given = [c for c in COORDINATES if c in points]
    if not given:
        raise ConfigError('path.waypoints gives no coordinate: add the values of those it '
                          f'constrains ({", ".join(COORDINATES)}) at its times t')
    if len(times) < 2:
        raise ConfigError('path.waypoints.t needs at least 2 times (the start and the end)')
    for c in given:
        if len(points[c]) != len(times):
            raise ConfigError(f'path.waypoints.{c} has {len(points[c])} values for the '
                              f'{len(times)} times of path.waypoints.t')
    for i in range(1, len(times)):
        if not times[i] > times[i - 1]:
            raise ConfigError(f'path.waypoints.t is not increasing: t[{i}] = {times[i]:g} s '
                              f'comes after t[{i - 1}] = {times[i - 1]:g} s')
    if times[0] != 0.0 or times[-1] != duration:
        raise ConfigError(f'path.waypoints.t runs from {times[0]:g} s to {times[-1]:g} s; it '
                          f'must run from 0 to path.duration = {duration:g} s')


@dataclass(frozen=True)
class PlantSpec:
    """How the plant integrates one control period, and when a trial counts as diverged."""

    substeps: int = number('RK4 steps per control period [-]', 1, 1, 100000, integer=True)
    runaway_angle: float = number('|angle| beyond which a trial counts as diverged [rad]',
                                  100.0, **POSITIVE)
    runaway_speed: float = number('|angular speed| beyond which a trial counts as diverged '
                                  '[rad/s]', 1000.0, **POSITIVE)

    def __post_init__(self):
        validate_fields(self, 'plant')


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
    task: TaskSpec = field(default_factory=TaskSpec)

    def __post_init__(self):
        check_truth(self.robot, self.plant_error, self.robust)
        sample_count(self.path.duration, self.controller.period_ns, self.path.max_samples)

    def to_dict(self):
        """Plain nested dict (lists for tuples), as in the YAML file."""
        def plain(value):
            if isinstance(value, dict):
                return {k: plain(v) for k, v in value.items()}
            if isinstance(value, (tuple, list)):
                return [plain(v) for v in value]
            return value
        data = asdict(self)
        data['path']['q'] = {joint: list(c) for joint, c in self.path.q}
        data['path']['waypoints'] = {k: list(v) for k, v in self.path.waypoints}
        return plain(data)


def check_truth(robot, plant_error, robust):
    """Refuse errors and half-widths that could make a true parameter impossible.

    Every drawn relative error lies in plant_error ± robust: 1 + that must stay positive (a
    stiffness, inertia or mass that keeps its sign) and a true centre of mass within its link.
    """
    for name in UNCERTAIN:
        half = getattr(robust, name)
        for centre in _values(getattr(plant_error, name)):
            if 1.0 + centre - half <= 0.0:
                raise ConfigError(
                    f'plant_error.{name} = {centre:g} with robust.{name} = {half:g} allows a '
                    f"true {name} of {1.0 + centre - half:g} times the model's: robust.{name} "
                    f'must be below 1 + plant_error.{name} = {1.0 + centre:g}')
    if robot.planar:
        com = joint_values('plant_error.com', plant_error.com, 2)
        for i, (lc, length) in enumerate(((robot.lc1, robot.l1), (robot.lc2, robot.l2))):
            largest = (1.0 + com[i] + robust.com) * lc
            if largest > length:
                raise ConfigError(
                    f'plant_error.com and robust.com allow a true lc{i + 1} of {largest:g} m, '
                    f'beyond the link length {length:g} m')


SECTIONS = {'robot': Robot, 'motor': Motor, 'path': PathSpec, 'controller': ControllerSpec,
            'plant': PlantSpec, 'study': StudySpec, 'plant_error': PlantError,
            'sensing': Sensing, 'robust': Robust, 'task': TaskSpec}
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


# Keys that describe one kind of robot or path only: an overlay that switches the kind drops the
# base's keys of the other kind (a URDF overlay on the planar arm, a joint path over a cartesian
# one), as if its section had been written whole.
PATH_SHARED = ('duration', 'singularity_margin', 'max_samples')


def _switched(section, base, overlay):
    """`base`'s section without the keys of another kind than `overlay` gives, if it does."""
    if section == 'robot':
        if overlay.get('urdf') and not base.get('urdf'):
            return {k: v for k, v in base.items() if k not in PLANAR_KEYS}
        if any(k in overlay for k in PLANAR_KEYS) and base.get('urdf'):
            return {k: v for k, v in base.items() if k not in ('urdf', 'tip_frame')}
    if section == 'path' and overlay.get('type', base.get('type')) != base.get('type'):
        return {k: v for k, v in base.items() if k in PATH_SHARED}
    return base


def _merge(base, overlay, section=None):
    """`base` with `overlay` on top: mappings merge key by key, anything else is replaced.

    A robot or path section of another kind replaces the base's keys of its kind (_switched).
    """
    if section is not None:
        base = _switched(section, base, overlay)
    merged = dict(base)
    for key, value in overlay.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value, key if section is None else None)
        else:
            merged[key] = value
    return merged


def params_document(config):
    """The Config as a ROS 2 parameters file's document, as rcl reads one.

    Unset keys, and empty lists or mappings whose default is empty, are left out (rcl cannot
    type an empty sequence, and reads an empty mapping as the parent of the keys after it): the
    nodes declare them with the same empty defaults, so nothing changes.
    """
    def empty(value):
        return value is None or (isinstance(value, (list, tuple, dict)) and not value)

    def default(section, key):
        f = SECTIONS[section].__dataclass_fields__[key]
        return None if f.default is MISSING else f.default

    return {'/**': {'ros__parameters': {
        section: {k: v for k, v in values.items()
                  if not (empty(v) and empty(default(section, k)))}
        for section, values in config.to_dict().items()}}}


def _parameters(path):
    path = Path(path)
    try:
        document = load_yaml(read_bounded_text(path, MAX_CONFIG_BYTES, 'parameters file'))
    except InputFileError as error:
        raise ConfigError(str(error)) from None
    except OSError as error:  # (missing, unreadable): named, not a bare [Errno 2]
        raise ConfigError(f'{path}: cannot read this parameters file: '
                          f'{error.strerror or error}') from None
    except yaml.YAMLError as error:
        raise ConfigError(f'{path}: not valid YAML: {error}') from error
    if not isinstance(document, dict) or not isinstance(document.get('/**'), dict):
        raise ConfigError(f"{path}: expected a ROS 2 parameters file with a '/**' node section")
    params = document['/**'].get('ros__parameters')
    if not isinstance(params, dict):
        raise ConfigError(f"{path}: '/**' has no ros__parameters mapping")
    robot = params.get('robot')
    if isinstance(robot, dict) and isinstance(robot.get('urdf'), str) and robot['urdf']:
        urdf = Path(robot['urdf'])
        if not urdf.is_absolute():  # relative to the file that names it
            params = {**params, 'robot': {**robot, 'urdf': str(path.resolve().parent / urdf)}}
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
