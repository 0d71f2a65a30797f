"""No import points up the layers: fjr_sim < fjr_controller < fjr_dlcc; fjr_ros beside them.

fjr_sim holds the models and the plant, fjr_controller the laws and trials, fjr_dlcc the studies
and supervisors; fjr_ros, the nodes' plumbing, may use the first two.

Reference: every `import` and `from … import` in the packages' sources, read by Python's own
parser (ast), function-level imports included. One exception is known and named: fjr_sim.params
assembles the whole Config, the controller's and the study's sections included (to move up).
"""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
ABOVE = {'fjr_sim': ('fjr_controller', 'fjr_dlcc'), 'fjr_controller': ('fjr_dlcc',),
         'fjr_ros': ('fjr_dlcc',)}
KNOWN = {('fjr_sim.params', 'fjr_controller.spec'), ('fjr_sim.params', 'fjr_dlcc.spec'),
         ('fjr_sim.params', 'fjr_dlcc.task_spec')}


def imported(path):
    """The fjr module names a source file imports, anywhere in it."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f'{node.module}.{alias.name}' for alias in node.names)
    return {n for n in names if n.split('.')[0].startswith('fjr_')}


def test_no_module_imports_a_layer_above_its_own():
    """Every upward import is listed in KNOWN (and KNOWN holds no stale entry)."""
    upward = set()
    for package, above in ABOVE.items():
        for path in sorted((REPO / package).glob('*.py')):
            module = f'{package}.{path.stem}'
            upward.update((module, name) for name in imported(path)
                          if name.split('.')[0] in above and name.count('.') == 1)
    assert upward == KNOWN
