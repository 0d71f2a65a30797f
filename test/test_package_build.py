"""The ament_python package as colcon builds and tests it, resolved the way `ros2 run` resolves it.

Reference: the layout of ros2cli's `ros2 pkg create --build-type ament_python` template
(lib/<pkg>/<exe>, share/<pkg>/package.xml, the ament index marker) and ament_index_python's
get_package_prefix, which `ros2 run` uses to find <prefix>/lib/<pkg>/<exe>.
"""

import ast
import os
from pathlib import Path
import sys
import time
import xml.etree.ElementTree as ET

from ros_fixtures import (
    EXECUTABLES,
    PACKAGE,
    REPO,
    build_workspace,
    colcon,
    report,
)

ENTRY_POINTS = {'plant': 'fjr_sim.node:main', 'controller': 'fjr_controller.node:main',
                'dlcc': 'fjr_dlcc.node:main', 'dlcc_hardware': 'fjr_dlcc.node_hardware:main',
                'state_publisher': 'fjr_sim.state_publisher_node:main'}
MODULES = ('fjr_sim', 'fjr_controller', 'fjr_dlcc')
COLCON_TEST_SELECTION = 'test_params'  # a pure module: `colcon test` of the whole suite nests it


def site_packages(prefix):
    """<prefix>/lib/pythonX.Y/site-packages of this interpreter's version."""
    return prefix / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}' / 'site-packages'


def test_colcon_build_installs_the_ament_python_layout(ros_workspace):
    """Executables in lib/fjr; package.xml, config, launch in share/fjr; the ament index marker."""
    prefix = ros_workspace.prefix
    for name in EXECUTABLES:
        path = prefix / 'lib' / PACKAGE / name
        assert path.is_file() and os.access(path, os.X_OK), f'{path} is not an executable'
    assert (prefix / 'share' / PACKAGE / 'package.xml').read_bytes() == (
        REPO / 'package.xml').read_bytes()
    assert (prefix / 'share' / PACKAGE / 'config' / 'paper.yaml').read_bytes() == (
        REPO / 'config' / 'paper.yaml').read_bytes()
    marker = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages' / PACKAGE
    assert marker.is_file()
    for launch_file in (REPO / 'launch').glob('*.py'):
        assert (prefix / 'share' / PACKAGE / 'launch' / launch_file.name).is_file()
    for module in MODULES:
        assert (site_packages(prefix) / module / '__init__.py').is_file()
        assert (site_packages(prefix) / module / 'node.py').is_file()
    assert (site_packages(prefix) / 'fjr_ros' / 'main.py').is_file()  # the nodes' plumbing
    assert ros_workspace.build_seconds < 120


def test_executables_are_the_console_scripts_of_setup_py(ros_workspace):
    """Each lib/fjr/<exe> runs this venv's Python on the entry point setup.py declares."""
    (egg_info,) = site_packages(ros_workspace.prefix).glob(f'{PACKAGE}-*.egg-info')
    entry_points = (egg_info / 'entry_points.txt').read_text()
    for name, target in ENTRY_POINTS.items():
        assert f'{name} = {target}' in entry_points
        shebang = ros_workspace.executable(name).read_text().splitlines()[0]
        interpreter = Path(shebang.removeprefix('#!').split()[0])
        assert interpreter.parent == Path(sys.executable).parent, shebang


def test_setup_bash_puts_the_install_first(ros_workspace):
    """After `source install/setup.bash`: the package prefix and its site-packages come first."""
    env = ros_workspace.env
    ament = env['AMENT_PREFIX_PATH'].split(os.pathsep)
    assert ament[0] == str(ros_workspace.prefix)
    assert sys.prefix in ament, 'the ROS wheels of this venv carry their own ament index'
    assert env['PYTHONPATH'].split(os.pathsep)[0] == str(site_packages(ros_workspace.prefix))
    assert env['COLCON_PREFIX_PATH'].split(os.pathsep)[0] == str(ros_workspace.install)


def test_ament_index_resolves_the_executables_like_ros2_run(ros_workspace):
    """get_package_prefix('fjr') is the install; launch_study.executable finds each node there.

    Run in a fresh interpreter with the sourced environment, outside the repository, so the
    modules must come from the install, not from the source tree.
    """
    resolved = ros_workspace.resolved
    prefix = ros_workspace.prefix
    assert resolved['prefix'] == str(prefix)
    assert resolved['share'] == str(prefix / 'share' / PACKAGE)
    assert resolved['executables'] == {
        name: str(prefix / 'lib' / PACKAGE / name) for name in EXECUTABLES}
    assert resolved['config'] == str(prefix / 'share' / PACKAGE / 'config' / 'paper.yaml')
    for module, path in resolved['modules'].items():
        assert Path(path).is_relative_to(site_packages(prefix)), (module, path)


def test_symlink_install_resolves_to_the_source_tree(tmp_path):
    """`colcon build --symlink-install` (what run.sh does) resolves too, to the repo's modules."""
    workspace = build_workspace(tmp_path / 'ws', '--symlink-install')
    prefix = workspace.prefix
    assert workspace.resolved['prefix'] == str(prefix)
    for name in EXECUTABLES:
        assert workspace.resolved['executables'][name] == str(prefix / 'lib' / PACKAGE / name)
    for module, path in workspace.resolved['modules'].items():
        assert Path(path).resolve() == (REPO / module / '__init__.py').resolve(), module
    assert Path(workspace.resolved['config']).resolve() == (REPO / 'config' / 'paper.yaml')


def test_setup_py_declares_the_test_dependencies_colcon_test_reads():
    """extras_require={'test': ['pytest', …]} (tests_require is ignored by current setuptools)."""
    tree = ast.parse((REPO / 'setup.py').read_text())
    (call,) = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
               and getattr(n.func, 'id', '') == 'setup']
    keywords = {k.arg: k.value for k in call.keywords}
    assert 'tests_require' not in keywords
    extras = ast.literal_eval(keywords['extras_require'])
    assert 'pytest' in extras['test']
    depends = {e.text for e in ET.parse(REPO / 'package.xml').getroot().iter('test_depend')}
    assert 'python3-pytest' in depends


def test_colcon_test_runs_pytest_on_the_package(ros_workspace, pytestconfig):
    """`colcon test --packages-select fjr` runs pytest on test/ and records its JUnit result.

    colcon test runs `python -m pytest` in the source tree with the install on PYTHONPATH and
    the package prefix on AMENT_PREFIX_PATH; unselected, that would be this whole suite again,
    so only a pure module is selected here (-k).
    """
    start = time.monotonic()
    result = colcon(ros_workspace.root, 'test', '--packages-select', PACKAGE,
                    '--return-code-on-test-failure', '--event-handlers', 'console_direct-',
                    '--pytest-args', '-k', COLCON_TEST_SELECTION, timeout=300)
    seconds = time.monotonic() - start
    assert result.returncode == 0, f'{result.stdout}\n{result.stderr}'
    junit = ET.parse(ros_workspace.root / 'build' / PACKAGE / 'pytest.xml').getroot()
    suite = junit if junit.tag == 'testsuite' else junit.find('testsuite')
    tests = int(suite.get('tests'))
    assert tests > 0, 'colcon test ran no test'
    assert int(suite.get('failures')) == 0 and int(suite.get('errors')) == 0
    files = {case.get('classname', '') for case in suite.iter('testcase')}
    assert files and all(COLCON_TEST_SELECTION in f for f in files), files
    report(pytestconfig, f'\ncolcon test -k {COLCON_TEST_SELECTION}: {tests} tests in '
                         f'{seconds:.1f} s')
