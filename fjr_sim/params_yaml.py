"""The YAML reader of fjr's parameters files: numbers as rcl reads them.

PyYAML's safe loader follows YAML 1.1, where a float needs a dot and a signed exponent: it reads
`1e12`, `1.0e12` and `-2.5E-3` as strings, while rcl (ROS 2's params file parser, which tries
strtol, then strtod) reads them as doubles; and it reads `1_000`, `1:30` and `0b101` as
integers, which rcl leaves strings. ParamsLoader is the safe loader with rcl's numbers instead:
floats with a dot, an exponent or both (YAML 1.2's syntax; `.inf`, `.nan`), integers in
decimal, `0x` hex or `0`-leading octal. Booleans are the safe loader's (true, yes, on, …) and
rcl's single letters too: rcl reads `y`, `Y`, `n`, `N` as booleans (rcl_yaml_param_parser), so
a list `[x, y]` is refused there ("Sequence should be of same type"); ParamsLoader reads them so
too, and ParamsDumper quotes them. Null and the rest are the safe loader's.
"""

import re
from types import MappingProxyType

import yaml

FLOAT_TAG = 'tag:yaml.org,2002:float'
INT_TAG = 'tag:yaml.org,2002:int'
BOOL_TAG = 'tag:yaml.org,2002:bool'
STR_TAG = 'tag:yaml.org,2002:str'
RCL_LETTERS = re.compile('^(?:y|Y|n|N)$')  # booleans to rcl, strings to YAML 1.1
FLOAT = re.compile('^(?:{})$'.format('|'.join((
    r'[-+]?(?:\.[0-9]+|[0-9]+\.[0-9]*)(?:[eE][-+]?[0-9]+)?',  # a dot: 1.0e12, -2.5E-3, .5, 5.
    r'[-+]?[0-9]+[eE][-+]?[0-9]+',  # an exponent: 1e12
    r'[-+]?\.(?:inf|Inf|INF)', r'\.(?:nan|NaN|NAN)'))))
INT = re.compile(r'^[-+]?(?:0|[1-9][0-9]*|0[0-7]+|0x[0-9a-fA-F]+)$')


class ParamsLoader(yaml.SafeLoader):
    """yaml.SafeLoader with the numbers and booleans of rcl's params file parser."""

    bool_values = MappingProxyType({**yaml.SafeLoader.bool_values, 'y': True, 'n': False})

    def construct_mapping(self, node, deep=False):
        """As the safe loader's; a key `y` or `n` stays a name (rcl reads keys as names)."""
        for key, _ in node.value:
            if isinstance(key, yaml.ScalarNode) and key.tag == BOOL_TAG and RCL_LETTERS.match(
                    key.value):
                key.tag = STR_TAG
        return super().construct_mapping(node, deep=deep)


ParamsLoader.yaml_implicit_resolvers = {
    first: [(tag, regexp) for tag, regexp in resolvers if tag not in (FLOAT_TAG, INT_TAG)]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
ParamsLoader.add_implicit_resolver(INT_TAG, INT, list('-+0123456789'))
ParamsLoader.add_implicit_resolver(FLOAT_TAG, FLOAT, list('-+0123456789.'))
ParamsLoader.add_implicit_resolver(BOOL_TAG, RCL_LETTERS, list('yYnN'))


def load_yaml(text):
    """The YAML document `text` as Python values, numbers read as rcl reads them."""
    return yaml.load(text, Loader=ParamsLoader)


class ParamsDumper(yaml.SafeDumper):
    """yaml.SafeDumper that quotes the strings ParamsLoader (and rcl) would read as numbers."""


ParamsDumper.yaml_implicit_resolvers = ParamsLoader.yaml_implicit_resolvers


def dump_yaml(data, **options):
    """`data` as YAML text that load_yaml and rcl read back as `data` (strings like '1e5' quoted).

    `options` are yaml.dump's (sort_keys=False, allow_unicode=True, …).
    """
    return yaml.dump(data, Dumper=ParamsDumper, **options)
