"""The parameter schema's building blocks: fields with a description, unit and allowed range.

Each section of the configuration (fjr_sim.params and the *_spec modules beside it) is a
frozen dataclass whose fields carry their description (with unit) and allowed range as metadata:
`__post_init__` validates from it (validate_fields), and the nodes declare their ROS parameters
from it (fjr_ros.parameters).
"""

from dataclasses import MISSING, field, fields
import math

_BARE_LETTER = " (a bare y or n in a params file is a boolean, as rcl reads it: quote it, 'y')"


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


def validate_fields(obj, section):
    """Check (and normalize: floats, tuples) every field of `obj` from its metadata."""
    for f in fields(obj):
        name, value, meta = f'{section}.{f.name}', getattr(obj, f.name), f.metadata
        kind = meta['kind']
        if value is None and meta.get('optional'):
            continue
        if kind == 'per_joint':
            if isinstance(value, (list, tuple)):
                if not value:
                    raise ConfigError(f'{name} must be a number or a non-empty list')
                for i, item in enumerate(value):
                    check_range(f'{name}[{i}]', item, *meta['range'])
                object.__setattr__(obj, f.name, tuple(float(v) for v in value))
            else:
                check_range(name, value, *meta['range'])
                object.__setattr__(obj, f.name, float(value))
        elif kind == 'joint_polynomials':
            object.__setattr__(obj, f.name, joint_polynomials(
                name, value, meta.get('mapping', 'joint names to coefficient lists')))
        elif kind in ('float', 'int'):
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
                    f'{name} = {value!r} is not one of {", ".join(map(repr, meta["choices"]))}'
                    + _BARE_LETTER * isinstance(value, bool))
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
                                      f'{", ".join(map(repr, meta["choices"]))}'
                                      + _BARE_LETTER * isinstance(item, bool))
            object.__setattr__(obj, f.name, tuple(
                float(v) for v in value) if kind == 'float_list' else tuple(value))


POSITIVE = {'lo': 0.0, 'lo_open': True}
NON_NEGATIVE = {'lo': 0.0}


def per_joint(doc, default=MISSING, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """A field with one value for every joint, or a list of one value per joint (chain order)."""
    meta = {'doc': doc, 'kind': 'per_joint', 'range': (lo, hi, lo_open, hi_open)}
    return field(default=default, metadata=meta)


def per_axis(doc, default=MISSING, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """A field with one value for the three axes x, y, z, or a list of three (its class checks).

    Validated, and declared as a ROS parameter, as a per_joint field: a number or a list.
    """
    return per_joint(doc, default, lo, hi, lo_open, hi_open)


def optional(doc, lo=-math.inf, hi=math.inf, lo_open=False, hi_open=False):
    """A numeric field that may be left out (None)."""
    meta = {'doc': doc, 'kind': 'float', 'optional': True, 'range': (lo, hi, lo_open, hi_open)}
    return field(default=None, metadata=meta)


def joint_values(name, value, n):
    """`value` of a per_joint field as a tuple of n floats; ConfigError if a list has not n."""
    if isinstance(value, tuple):
        if len(value) != n:
            raise ConfigError(f'{name} has {len(value)} values; the arm has {n} joints '
                              '(give one value per joint, or one for all)')
        return value
    return (float(value),) * n


def joint_polynomials(name, value, mapping='joint names to coefficient lists'):
    """A mapping of names to number lists (path.q, path.waypoints) as (name, numbers) pairs.

    Hashable, in the given order; `mapping` says in errors what it must map.
    """
    if isinstance(value, tuple) and all(isinstance(v, tuple) and len(v) == 2 for v in value):
        value = dict(value)
    if not isinstance(value, dict):
        raise ConfigError(f'{name} must map {mapping}, got {value!r}')
    out = []
    for joint, coefficients in value.items():
        if not isinstance(coefficients, (list, tuple)) or not coefficients:
            raise ConfigError(f'{name}.{joint} must be a non-empty list of numbers')
        for i, c in enumerate(coefficients):
            check_range(f'{name}.{joint}[{i}]', c)
        out.append((str(joint), tuple(float(c) for c in coefficients)))
    return tuple(out)
