"""Node parameters from the Config dataclasses' metadata, and Config sections built back from them.

Each field of fjr_sim.params (and the controller's and study's sections) is declared as a
`section.field` parameter with its type, description (unit) and range; integers are taken for
doubles as fjr_sim.params does; `config_sections_from_parameters` validates the sections back;
`section_parameters` turns a Config into the Parameters a supervisor sends.
"""

from dataclasses import asdict, fields
from pathlib import Path
import sys

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterUninitializedException
from rclpy.parameter import Parameter

from fjr_sim.params import (
    SECTIONS,
    ConfigError,
    build_section,
    default_config_path,
    load_config,
)
from fjr_sim.path import PathError
from fjr_sim.schema import field_description

LARGEST = sys.float_info.max
_PARAMETER_TYPES = {
    'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
    'str': ParameterType.PARAMETER_STRING, 'bool': ParameterType.PARAMETER_BOOL,
    'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'str_list': ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor_of(f, name):
    """ParameterDescriptor of a params.py field: type, description with unit, and range."""
    meta = f.metadata
    d = ParameterDescriptor(name=name, type=_PARAMETER_TYPES[meta['kind']],
                            description=field_description(f))
    if meta['kind'] == 'float':
        lo, hi = meta['range'][:2]
        d.floating_point_range = [FloatingPointRange(
            from_value=max(lo, -LARGEST), to_value=min(hi, LARGEST), step=0.0)]
    elif meta['kind'] == 'int':
        lo, hi = meta['range'][:2]
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d


def as_declared_type(parameter, declared):
    """`parameter` with an integer (array) value as doubles if `declared` is a double (array) type.

    A params file's `m1: 1` or `poles: [-10]` is typed integer by rclpy; fjr_sim.params takes
    such values as floats for the pure tools, and so do the nodes. Other parameters unchanged.
    """
    if declared == ParameterType.PARAMETER_DOUBLE and parameter.type_ == Parameter.Type.INTEGER:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    if (declared == ParameterType.PARAMETER_DOUBLE_ARRAY
            and parameter.type_ == Parameter.Type.INTEGER_ARRAY):
        return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY,
                         [float(v) for v in parameter.value])
    return parameter


def declare(node, name, default, descriptor):
    """node.declare_parameter, taking an integer override of a double parameter as a double.

    The overrides (params file, `-p`) are rclpy's `Node._parameter_overrides` (rclpy pinned in
    requirements.txt; test_nodes checks an integer params file), the only place they are seen
    before declare_parameter refuses their type.
    """
    declared = (descriptor.type if descriptor.type != ParameterType.PARAMETER_NOT_SET
                else Parameter.Type.from_parameter_value(default).value)
    override = node._parameter_overrides.get(name)
    if override is not None:
        node._parameter_overrides[name] = as_declared_type(override, declared)
    return node.declare_parameter(name, default, descriptor)


def accept_integers_for_doubles(node):
    """Set-parameters requests (services, `ros2 param set`) get as_declared_type too."""

    def convert(parameters):
        return [as_declared_type(p, node.describe_parameter(p.name).type)
                if node.has_parameter(p.name) else p for p in parameters]

    node.add_pre_set_parameters_callback(convert)


JOINT_POLYNOMIALS = 'joint_polynomials'
PLANAR_ONLY = ('l1', 'l2', 'm1', 'm2', 'lc1', 'lc2', 'I1', 'I2', 'm_ee')
CARTESIAN_ONLY = ('x', 'y')  # the packaged defaults' cartesian polynomials


def _kind(f):
    return f.metadata['kind']


def _dynamic(f, name):
    """Descriptor of a field that takes a number or a list (per_joint) or may be unset."""
    return ParameterDescriptor(name=name, dynamic_typing=True, description=field_description(f))


def _override(node, name):
    parameter = node._parameter_overrides.get(name)
    return None if parameter is None else parameter.value


def section_defaults(node, section, defaults):
    """The defaults of `section`'s fields, as the node's overrides make them consistent.

    The packaged defaults describe the planar arm of config/paper.yaml along a cartesian path;
    a params file that gives robot.urdf (or path.type: joint) leaves the planar keys unset (or
    path.x and path.y empty), as load_config of that file would.
    """
    values = asdict(getattr(defaults, section))
    if section == 'robot' and _override(node, 'robot.urdf'):
        values.update({k: None for k in PLANAR_ONLY})
    if section == 'path':
        kind = _override(node, 'path.type')
        waypoints = any(k.startswith('path.waypoints.') for k in node._parameter_overrides)
        if kind in ('joint', 'bspline') or waypoints:
            values.update({k: () for k in CARTESIAN_ONLY})
        if kind == 'cartesian':
            values['q'] = ()
    return values


def joint_polynomial_names(node, name, default):
    """`<name>.<joint>` parameter names of a joint_polynomials field: defaults, then overrides.

    A params file's nested `path: {q: {joint1: [...]}}` reaches rclpy as `path.q.joint1`.
    """
    prefix = f'{name}.'
    names = [f'{prefix}{joint}' for joint, _ in default]
    names += [k for k in node._parameter_overrides if k.startswith(prefix) and k not in names]
    return names


def declare_config_parameters(node, sections, defaults):
    """Declare `section.field` parameters of the given Config sections, defaults from `defaults`.

    The node's `--params-file` overrides them (integers where floats are expected taken as
    floats); an empty list default is declared by type only. A per_joint field (one number or
    one per joint) is dynamically typed; an optional field without a value is declared unset
    (dynamically typed); path.q is declared as `path.q.<joint>` for each joint it names.
    """
    for section in sections:
        values = section_defaults(node, section, defaults)
        for f in fields(SECTIONS[section]):
            name = f'{section}.{f.name}'
            value = values[f.name]
            kind = _kind(f)
            if kind == JOINT_POLYNOMIALS:
                given = dict(value)
                for full in joint_polynomial_names(node, name, value):
                    joint = full[len(name) + 1:]
                    d = ParameterDescriptor(
                        name=full, type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                        description=f'{field_description(f)} ({joint})')
                    declare(node, full, list(given.get(joint, ()))
                            or Parameter.Type.DOUBLE_ARRAY, d)
                continue
            if kind == 'per_joint' or (value is None and f.metadata.get('optional')):
                if isinstance(value, tuple):
                    value = list(value)
                declare(node, name, value, _dynamic(f, name))
                continue
            if isinstance(value, tuple):
                value = list(value)
            d = descriptor_of(f, name)
            declare(node, name, value if value != [] else Parameter.Type(d.type), d)


def parameter_value(node, name, pending=None):
    """A parameter's value (a pending change first); () for an unset typed list."""
    if pending and name in pending:
        parameter = pending[name]
    else:
        try:
            parameter = node.get_parameter(name)
        except ParameterUninitializedException:
            return ()
    value = parameter.value
    if parameter.type_ == Parameter.Type.NOT_SET:
        return ()
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return tuple(value.tolist() if hasattr(value, 'tolist') else value)
    return value


def _field_value(node, section, f, pending):
    name = f'{section}.{f.name}'
    kind = _kind(f)
    if kind == JOINT_POLYNOMIALS:
        prefix = f'{name}.'
        names = [k for k in node._parameters if k.startswith(prefix)]
        names += [k for k in pending if k.startswith(prefix) and k not in names]
        out = {}
        for full in names:
            coefficients = parameter_value(node, full, pending)
            if coefficients != ():
                out[full[len(prefix):]] = coefficients
        return out if out else ()
    value = parameter_value(node, name, pending)
    if f.metadata.get('optional') and value == ():
        return None
    if section == 'robot' and f.name == 'urdf' and value:
        return resolved_urdf(value)
    return value


def resolved_urdf(value):
    """robot.urdf as an absolute path: a relative one is taken against the current directory.

    ConfigError if the file is not there (naming both, so that the user sees where it looked).
    """
    path = Path(value)
    if path.is_absolute():
        return value
    resolved = Path.cwd() / path
    if not resolved.is_file():
        raise ConfigError(
            f'robot.urdf = {value!r} is relative: taken against the current directory '
            f'{Path.cwd()}, {resolved} is not a file (give an absolute path, e.g. '
            f'-p robot.urdf:=/path/to/arm.urdf)')
    return str(resolved)


def config_sections_from_parameters(node, sections, defaults, changes=()):
    """The Config sections built from the node's parameters with `changes` applied (validated)."""
    pending = {p.name: p for p in changes}
    built = {}
    for section in sections:
        values = asdict(getattr(defaults, section))
        for f in fields(SECTIONS[section]):
            values[f.name] = _field_value(node, section, f, pending)
        built[section] = build_section(section, values)
    return built


def refusing_invalid(build):
    """A set-parameters callback that refuses the changes `build(changes)` rejects, with why."""

    def check(parameters):
        try:
            build(parameters)
        except (ConfigError, PathError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    return check


def declare_config(node, sections):
    """Declare the Config `sections` as parameters; returns the defaults they override.

    The defaults are the packaged Config (share/fjr/config/paper.yaml).
    """
    path = default_config_path()
    node.get_logger().debug(f'defaults from {path}')
    defaults = load_config(path)
    declare_config_parameters(node, sections, defaults)
    return defaults


def section_parameters(config, sections):
    """Rclpy Parameters `section.field` of a Config's sections, typed as the nodes declare them.

    path.q goes as `path.q.<joint>` (as ROS flattens the params file's mapping); an optional
    field without a value (a URDF robot's planar keys) is not sent: the nodes, started with the
    same params file, have it unset too.
    """
    out = []
    for section in sections:
        values = getattr(config, section)
        for name in SECTIONS[section].__dataclass_fields__:
            value = getattr(values, name)
            full = f'{section}.{name}'
            if _kind(SECTIONS[section].__dataclass_fields__[name]) == JOINT_POLYNOMIALS:
                out += [Parameter(f'{full}.{joint}', Parameter.Type.DOUBLE_ARRAY, list(c))
                        for joint, c in value]
            elif value is None:
                continue
            elif isinstance(value, tuple):
                kind = (Parameter.Type.STRING_ARRAY if value and isinstance(value[0], str)
                        else Parameter.Type.DOUBLE_ARRAY)
                out.append(Parameter(full, kind, list(value)))
            else:
                out.append(Parameter(full, value=value))
    return out
