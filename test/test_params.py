"""Parameter validation: every invalid field is refused naming it; the YAML loader; the defaults.

References: the allowed ranges written here from the physics and docs/design.md (not read from
fjr_sim.params' metadata), docs/design.md §1's default robot, and package.xml's <version>.
"""

from dataclasses import MISSING, fields, replace
import math
from pathlib import Path
import re
import xml.etree.ElementTree as ET

import pytest

import fjr_sim
from fjr_sim.arm import param_layout
from fjr_sim.controller_spec import ControllerSpec
from fjr_sim.params import (
    Config,
    ConfigError,
    Motor,
    PathSpec,
    PlantError,
    PlantSpec,
    Robot,
    Robust,
    Sensing,
    config_from_dict,
    load_config,
)
from fjr_sim.params_yaml import dump_yaml
from fjr_sim.robot import parameters
from fjr_sim.study_spec import StudySpec

REPO = Path(__file__).resolve().parent.parent
SECTION_CLASSES = {'robot': Robot, 'motor': Motor, 'path': PathSpec, 'controller': ControllerSpec,
                   'plant': PlantSpec, 'study': StudySpec, 'plant_error': PlantError,
                   'sensing': Sensing, 'robust': Robust}
UNCERTAIN = ('K', 'Jr', 'mass', 'com', 'inertia')
PLANAR = ('l1', 'l2', 'm1', 'm2', 'lc1', 'lc2', 'I1', 'I2')
NAN, INF = math.nan, math.inf

# Values each field must refuse because of its meaning (the paper robot has l1 = l2 = 1 m, study
# tolerance 5 g, payload_step 0.25 kg).
INVALID = {
    'robot': {
        'l1': [0.0, -1.0], 'l2': [0.0, -1.0], 'm1': [-1.0], 'm2': [-0.1],
        'lc1': [-0.1, 1.01], 'lc2': [-0.1, 1.5], 'I1': [-1.0], 'I2': [-1e-3], 'm_ee': [-0.5],
        'Jr': [0.0, -3.0, (3.0, 0.0), ()], 'K': [0.0, -20.0, (20.0, -1.0)],
        'payload_gyration': [-0.01, (0.1, -0.01, 0.1), (0.1, 0.1), (0.1, 0.1, 0.1, 0.1), (NAN,),
                             INF, ()],
        'payload_com': [(NAN, 0.0, 0.0), (0.0, INF, 0.0), (0.1, 0.0), (0.0, 0.0, 0.0, 0.0),
                        ('a',)],
        # A URDF together with the planar arm's l1 … m_ee; an empty frame; gravity not 3-D.
        'urdf': ['arm.urdf'], 'tip_frame': [5], 'gravity': [(0.0, 0.0), (NAN, 0.0, 0.0)],
    },
    'motor': {'tau_stall': [0.0, -0.424, (0.424, 0.0)], 'w_noload': [0.0, -1.0, (1.0, -1.0)]},
    'path': {
        # Without x (or y) the paper's path is one of y (x) alone: it needs seed_q.
        'x': [(), (NAN,), (1.0, INF), ('a',), (None,)], 'y': [(), (NAN,), ('1.05',)],
        'z': [(NAN,), ('a',)], 'roll': [(INF,), ('a',)], 'pitch': [(NAN,)], 'yaw': [(None,)],
        # seed_q not finite; waypoints together with the polynomials x, y, or not a mapping.
        'seed_q': [(NAN, 0.0), ('a',)],
        'waypoints': [{'t': (0.0, 5.0), 'z': (0.0, 0.0)}, {'t': (NAN,)}, ('a',)],
        'duration': [0.0, -5.0], 'elbow': ['up', 'Positive', ''],
        'type': ['polar', 'Joint', ''],
        # q is for joint paths (this one is cartesian), and must map names to numbers.
        'q': [{'joint1': (0.0,)}, {'joint1': ()}, {'joint1': (NAN,)}, ('a',)],
        # knots are for bspline paths (this one is cartesian), and must be numbers.
        'knots': [(0.0, 1.0), (NAN,)],
        'singularity_margin': [-0.01, 1.0, 1.5],
        'max_samples': [0, -1, 2 ** 63, 1.5],
    },
    'controller': {
        'method': ['pid', 'LINK_FL', ['link_fl']], 'poles': [(NAN,), ('a',), (INF,), ()],
        'gains': [(NAN,), ('k',)], 'rate_hz': [0.0, -1.0, 2e6, 3.0, 7.0],
        'initial_state': ['random', 'Design'], 'model_knows_payload': ['yes', 1, 0, None],
        'model_payload': [-1.0], 'predict_steps': [-1, 101, 1.5],
    },
    'plant': {
        'substeps': [0, -1, 100001, 1.5, 2.0], 'runaway_angle': [0.0, -1.0],
        'runaway_speed': [0.0, -1.0],
    },
    'study': {
        'name': ['', 'a b', 'x/y', '../up'],
        'methods': [(), ('pid',), ('link_fl', 'x'), ('link_fl', 'joint_fl', 'link_fl')],
        # A tolerance below 1e-6 kg; a max_payload 1e12 kg: 1024 float spacings there are 0.125 kg
        # (tolerance 5 g); over 10⁴ payload steps of 0.25 kg.
        'r_p': [0.0, -0.0079], 'tolerance': [0.0, -0.005, 1e-300, 9.9e-7],
        'payload_step': [0.001, 0.0], 'max_payload': [0.1, 0.0, 1e12, 2500.25],
        'probe_steps': [-1, 101, 1.5], 'm_ref': [0.0, -1.0],
    },
    # A relative error of −1 or below would make the true parameter zero or negative.
    'plant_error': {name: [-1.0, -1.5, (0.0, -1.0), ()] for name in UNCERTAIN},
    'sensing': {'delay_steps': [-1, 1.5, 1_000_001], 'position_noise': [-1e-3],
                'velocity_noise': [-0.1], 'encoder_resolution': [-1e-4], 'seed': [-1, 2 ** 63]},
    # A half-width of 1 or more could draw a mass or stiffness of zero or below.
    'robust': {'draws': [-1, 0.5], 'seed': [-1, 1.5],
               **{name: [-0.1, 1.0, 1.5] for name in UNCERTAIN}},
}

# Values of the wrong type for every field, by its annotation.
WRONG_TYPE = {
    float: ['abc', None, True, NAN, INF, -INF, [1.0]],
    # per joint: a number or a list of numbers.
    object: ['abc', None, True, NAN, INF, ('a',), (1.0, NAN), {'joint1': 1.0}],
    int: ['2', None, True, NAN],
    str: [5, None, ('a',)],
    bool: ['true', 2.0],
    tuple: [5, -10.0, 'abc', None],
}


def _cases():
    for section, cls in SECTION_CLASSES.items():
        for f in fields(cls):
            values = INVALID[section].get(f.name, []) + WRONG_TYPE[_annotation(f)]
            for value in values:
                if (section, f.name, value) == ('robot', 'm_ee', None):
                    continue  # left out: no end-effector mass (test_m_ee_defaults_to_zero)
                yield pytest.param(section, f.name, value, id=f'{section}.{f.name}={value!r}')


def _annotation(f):
    """The field's annotated type (also when annotations are strings)."""
    return {t.__name__: t for t in WRONG_TYPE}.get(f.type, f.type)


def test_every_field_has_invalid_values():
    """The tables above cover every field of every parameter dataclass (new fields too)."""
    for section, cls in SECTION_CLASSES.items():
        names = {f.name for f in fields(cls)}
        assert names == set(INVALID[section]), section
        for f in fields(cls):
            assert _annotation(f) in WRONG_TYPE, f'{section}.{f.name}: {f.type}'


@pytest.mark.parametrize(('section', 'name', 'value'), list(_cases()))
def test_invalid_field_is_refused_naming_it(paper_config, section, name, value):
    """An invalid value gives a ConfigError whose message names the field, e.g. 'robot.K'."""
    with pytest.raises(ConfigError) as error:
        replace(getattr(paper_config, section), **{name: value})
    assert f'{section}.{name}' in str(error.value)


def test_m_ee_defaults_to_zero(paper_config):
    """robot.m_ee left out (None) means no end-effector mass: 0 kg."""
    assert replace(paper_config.robot, m_ee=None).m_ee == 0.0


@pytest.mark.parametrize('values', [(20.0, 20.0, 20.0), (20.0,)])
def test_a_per_joint_list_of_the_wrong_length_is_refused_naming_it(paper_config, values):
    """robot.K with 3 (or 1) values for the 2-joint paper arm is refused when the arm is built."""
    robot = replace(paper_config.robot, K=values)
    with pytest.raises(ConfigError, match=rf'robot\.K has {len(values)} values; the arm has 2'):
        parameters(robot, 0.0)
    p = parameters(replace(paper_config.robot, K=(20.0, 30.0)), 0.0)
    assert tuple(p[param_layout(2)['K']]) == (20.0, 30.0)


def test_valid_values_are_accepted(paper_config):
    """Boundary values inside the ranges are accepted (the validation is not over-eager)."""
    replace(paper_config.robot, m1=0.0, I1=0.0, lc1=1.0, lc2=0.0, m_ee=2.0, K=(20.0, 30.0),
            Jr=(3.0, 1.0), gravity=(0.0, -9.81, 0.0))
    replace(paper_config.plant_error, K=(0.1, -0.1), mass=-0.5)
    replace(paper_config.path, singularity_margin=0.0, elbow='negative')
    replace(paper_config.controller, method='rotor_fl', rate_hz=500.0, gains=(100.0, 20.0))
    replace(paper_config.plant, substeps=100000)
    replace(paper_config.study, methods=('feedforward',), payload_step=0.005, probe_steps=0,
            name='my-study_2')


def _write(tmp_path, params, name='config.yaml'):
    path = tmp_path / name
    # (dump_yaml: a bare `y`, as in task.tip_coordinates, is a boolean to rcl and load_config)
    path.write_text(dump_yaml({'/**': {'ros__parameters': params}}, allow_unicode=True))
    return path


@pytest.fixture
def params(paper_config):
    """The paper configuration as the plain `ros__parameters` mapping of a YAML file."""
    return {'use_sim_time': True, **paper_config.to_dict()}


def test_yaml_round_trip(tmp_path, params, paper_config):
    """A file written from config/paper.yaml's values loads back equal."""
    assert load_config(_write(tmp_path, params)) == paper_config
    assert config_from_dict(paper_config.to_dict()) == paper_config


@pytest.mark.parametrize('section', list(SECTION_CLASSES))
def test_unknown_key_is_refused_naming_it(tmp_path, params, section):
    """An unknown key in any section is refused, named with its section ('robot.stiffness')."""
    params[section]['stiffness'] = 1.0
    with pytest.raises(ConfigError, match=re.escape(f'{section}.stiffness')):
        load_config(_write(tmp_path, params))


def test_unknown_section_is_refused_naming_it(tmp_path, params):
    """An unknown section (a mapping at the top level) is refused, named."""
    params['robots'] = {'l1': 1.0}
    with pytest.raises(ConfigError, match='robots'):
        load_config(_write(tmp_path, params))


@pytest.mark.parametrize('section', ['robot', 'motor', 'path'])
def test_missing_required_section_is_refused_naming_it(tmp_path, params, section):
    """robot, motor and path have no defaults: a file without one is refused, naming it."""
    del params[section]
    with pytest.raises(ConfigError, match=f'no {section} section'):
        load_config(_write(tmp_path, params))


@pytest.mark.parametrize('section', ['controller', 'plant', 'study'])
def test_missing_optional_section_takes_defaults(tmp_path, params, section):
    """controller, plant and study may be left out: their dataclass defaults apply."""
    del params[section]
    assert getattr(load_config(_write(tmp_path, params)), section) == SECTION_CLASSES[section]()


REQUIRED_KEYS = [(section, f.name) for section, cls in SECTION_CLASSES.items()
                 for f in fields(cls) if f.default is MISSING and f.default_factory is MISSING]


def test_required_keys_are_the_physical_description():
    """Exactly the robot, the motor and the path's polynomials and duration have no defaults."""
    assert {f'{s}.{n}' for s, n in REQUIRED_KEYS} == (
        {'robot.Jr', 'robot.K', 'motor.tau_stall', 'motor.w_noload', 'path.duration'})


@pytest.mark.parametrize('name', PLANAR)
def test_missing_planar_key_without_urdf_is_refused_naming_it(tmp_path, params, name):
    """Without robot.urdf the planar arm's l1 … I2 are required (m_ee is optional)."""
    del params['robot'][name]
    with pytest.raises(ConfigError, match=rf'missing key.*robot\.{name}.*robot\.urdf'):
        load_config(_write(tmp_path, params))


@pytest.mark.parametrize('axis', ['x', 'y'])
def test_cartesian_path_without_x_or_y_needs_a_seed(tmp_path, params, axis):
    """path.type = cartesian (the default) without path.x or path.y constrains the other alone.

    Only x and y alone take the planar arm's analytic inverse (path.elbow): a path of one of
    them needs path.seed_q, refused naming it and the coordinate given.
    """
    del params['path'][axis]
    other = 'y' if axis == 'x' else 'x'
    with pytest.raises(ConfigError, match=rf'path\.seed_q is needed for a cartesian path of '
                                          rf'path\.{other}:'):
        load_config(_write(tmp_path, params))


def test_a_cartesian_path_needs_a_coordinate(tmp_path, params):
    """Neither polynomials nor waypoints: refused, naming what a cartesian path may give."""
    del params['path']['x'], params['path']['y']
    with pytest.raises(ConfigError, match=r'path\.type = cartesian needs the coordinates it '
                                          r'constrains: any of the polynomials path\.x, '):
        load_config(_write(tmp_path, params))


@pytest.mark.parametrize(('section', 'name'), REQUIRED_KEYS)
def test_missing_key_is_refused_naming_it(tmp_path, params, section, name):
    """A missing required key is refused, named with its section ('robot.K')."""
    del params[section][name]
    with pytest.raises(ConfigError, match=rf'missing key.*{re.escape(section + "." + name)}'):
        load_config(_write(tmp_path, params))


def test_invalid_value_in_yaml_names_file_and_field(tmp_path, params):
    """A bad value in a file is refused with the file's path and the field's name."""
    params['robot']['K'] = -20.0
    path = _write(tmp_path, params)
    with pytest.raises(ConfigError) as error:
        load_config(path)
    assert str(path) in str(error.value) and 'robot.K' in str(error.value)


@pytest.mark.parametrize('text', [
    'robot: {l1: 1.0}\n',  # not a ROS 2 parameters file
    '/**:\n  other: {}\n',  # no ros__parameters
    '/**: [1, 2]\n',
    '/**:\n  ros__parameters: {robot: {l1: [1.0\n',  # not valid YAML
])
def test_malformed_file_is_refused(tmp_path, text):
    """Files that are not ROS 2 parameters files, or not YAML, are refused with the path."""
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=re.escape('bad.yaml')):
        load_config(path)


def test_paper_yaml_has_the_design_defaults():
    """config/paper.yaml holds docs/design.md §1's default robot, motor, path, rate and R_p."""
    config = load_config(REPO / 'config' / 'paper.yaml')
    assert isinstance(config, Config)
    r = config.robot
    assert (r.l1, r.l2, r.m1, r.m2, r.lc1, r.lc2, r.m_ee, r.Jr, r.K) == (
        1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.0, 3.0, 20.0)
    assert r.I1 == pytest.approx(1.0 / 12.0, rel=1e-14)
    assert r.I2 == pytest.approx(1.0 / 12.0, rel=1e-14)
    assert (config.motor.tau_stall, config.motor.w_noload) == (0.424, 1.0)
    path = config.path
    assert (path.x, path.y, path.duration, path.elbow) == (
        (1.05, 0.0, -0.02), (1.05, 0.0, 0.01), 5.0, 'positive')
    assert config.controller.rate_hz == 1000.0
    assert config.controller.period_ns == 1_000_000
    assert config.controller.poles == (-10.0,)
    assert config.study.r_p == 0.0079
    assert set(config.study.methods) == {'link_fl', 'rotor_fl', 'joint_fl', 'feedforward'}


def test_version_matches_package_xml():
    """fjr_sim.__version__ is package.xml's <version> (setup.py reads the same field)."""
    version = ET.parse(REPO / 'package.xml').getroot().findtext('version')
    assert version and fjr_sim.__version__ == version


@pytest.mark.parametrize(('name', 'centre', 'half'), [
    ('K', -0.2, 0.8), ('Jr', -0.5, 0.5), ('mass', -0.9, 0.2), ('inertia', -0.3, 0.7),
    ('com', (0.0, -0.5), 0.5)])
def test_a_half_width_that_reaches_a_nonpositive_parameter_is_refused(paper_config, name, centre,
                                                                      half):
    """plant_error.p − robust.p ≤ −1 would draw (1 + e)·p ≤ 0: refused naming robust.p.

    Reference: 1 + centre − half ≤ 0 for every case above, by hand.
    """
    with pytest.raises(ConfigError, match=rf'robust\.{name}') as error:
        replace(paper_config, plant_error=PlantError(**{name: centre}),
                robust=Robust(**{name: half}))
    assert f'plant_error.{name}' in str(error.value)


def test_a_centre_of_mass_drawn_beyond_its_link_is_refused(paper_config):
    """lc1 = 0.5 m on a 1 m link: (1 + 0.6 + 0.5)·0.5 m = 1.05 m > l1 is refused, 1.0 m is not."""
    with pytest.raises(ConfigError, match=r'lc1 of 1\.05 m, beyond the link length 1 m'):
        replace(paper_config, plant_error=PlantError(com=0.6), robust=Robust(com=0.5))
    with pytest.raises(ConfigError, match=r'lc2 of 1\.05 m, beyond the link length 1 m'):
        replace(paper_config, plant_error=PlantError(com=(0.0, 0.6)), robust=Robust(com=0.5))
    replace(paper_config, plant_error=PlantError(com=0.5), robust=Robust(com=0.5))
