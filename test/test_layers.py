"""No import points up the layers: fjr_sim < fjr_controller < fjr_dlcc; fjr_ros beside them.

fjr_sim holds the models and the plant, fjr_controller the laws and trials, fjr_dlcc the studies
and supervisors; fjr_ros, the nodes' plumbing, may use the first two.

Reference: every `import` and `from … import` in the packages' sources, read by Python's own
parser (ast), function-level imports included. The configuration's schema, every section of it,
is in fjr_sim (fjr_sim.params and the *_spec modules): the law registry takes its names from it.
"""

import ast
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ('fjr_sim', 'fjr_controller', 'fjr_dlcc', 'fjr_ros')
ABOVE = {'fjr_sim': ('fjr_controller', 'fjr_dlcc'), 'fjr_controller': ('fjr_dlcc',),
         'fjr_ros': ('fjr_dlcc',)}


def _script_block(node):
    """`if __name__ == '__main__':`, a module's script: it runs as module __main__, not as it."""
    test = getattr(node, 'test', None)
    return (isinstance(node, ast.If) and isinstance(test, ast.Compare)
            and isinstance(test.left, ast.Name) and test.left.id == '__name__'
            and [getattr(c, 'value', None) for c in test.comparators] == ['__main__'])


def imported(path, script=True):
    """The fjr module names a source file imports, anywhere (its script block only if `script`)."""
    tree = ast.parse(path.read_text(), str(path))
    if not script:
        tree.body = [node for node in tree.body if not _script_block(node)]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f'{node.module}.{alias.name}' for alias in node.names)
    return {n for n in names if n.split('.')[0].startswith('fjr_')}


def test_no_module_imports_a_layer_above_its_own():
    """No module of a package imports a module of a package above it."""
    upward = set()
    for package, above in ABOVE.items():
        for path in sorted((REPO / package).rglob('*.py')):
            upward.update((module_name(path), name) for name in imported(path)
                          if name.split('.')[0] in above)
    assert upward == set()


def module_name(path):
    """fjr_sim/params.py -> fjr_sim.params; a package's __init__.py -> the package."""
    parts = path.relative_to(REPO).with_suffix('').parts
    return '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)


def test_no_modules_import_each_other():
    """The import graph of fjr's modules has no cycle (a module's script block aside)."""
    paths = {module_name(p): p for package in PACKAGES
             for p in sorted((REPO / package).rglob('*.py'))}
    edges = {m: {n for n in imported(p, script=False) if n in paths and n != m}
             for m, p in paths.items()}

    def reach(start):
        seen, todo = set(), list(edges[start])
        while todo:
            m = todo.pop()
            if m not in seen:
                seen.add(m)
                todo.extend(edges[m])
        return seen

    cycles = sorted(m for m in paths if m in reach(m))
    assert cycles == []
