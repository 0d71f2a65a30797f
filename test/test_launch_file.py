"""launch/study.launch.py, checked statically: `launch` and `launch_ros` are not installed here.

Reference: the launch file's syntax tree (ast), and setup.py's data_files for what colcon installs.
The file must parse, define generate_launch_description, start the executables plant, controller
and dlcc of package fjr with use_sim_time, keep DDS on this host and end with the supervisor.
"""

import ast
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
LAUNCH_FILE = REPO / 'launch' / 'study.launch.py'
EXECUTABLES = {'plant', 'controller', 'dlcc'}


@pytest.fixture(scope='module')
def tree():
    return ast.parse(LAUNCH_FILE.read_text(encoding='utf-8'), filename=str(LAUNCH_FILE))


def calls_named(tree, name):
    """Every call whose function is `name` or `<something>.name`."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            f = node.func
            if (isinstance(f, ast.Name) and f.id == name) or (
                    isinstance(f, ast.Attribute) and f.attr == name):
                found.append(node)
    return found


def keyword(call, name):
    """The literal value of keyword argument `name` of a call (None if absent or not literal)."""
    for k in call.keywords:
        if k.arg == name:
            try:
                return ast.literal_eval(k.value)
            except ValueError:
                return k.value
    return None


def imported_names(tree):
    """{name: module} of every `from module import name`."""
    return {alias.name: node.module for node in ast.walk(tree)
            if isinstance(node, ast.ImportFrom) for alias in node.names}


def test_defines_generate_launch_description_returning_a_launch_description(tree):
    functions = [n for n in tree.body if isinstance(n, ast.FunctionDef)]
    generate = [f for f in functions if f.name == 'generate_launch_description']
    assert generate, 'no top-level generate_launch_description()'
    assert not generate[0].args.args, 'ros2 launch calls it without arguments'
    assert any(isinstance(n, ast.Return) and n.value is not None
               for n in ast.walk(generate[0]))
    assert calls_named(generate[0], 'LaunchDescription')


def test_imports_the_standard_launch_api(tree):
    names = imported_names(tree)
    assert names.get('Node') == 'launch_ros.actions'
    assert names.get('LaunchDescription') == 'launch'
    assert names.get('get_package_share_directory') == 'ament_index_python.packages'


def test_starts_plant_controller_and_dlcc_of_package_fjr_with_sim_time(tree):
    nodes = calls_named(tree, 'Node')
    assert {keyword(n, 'executable') for n in nodes} == EXECUTABLES
    for node in nodes:
        assert keyword(node, 'package') == 'fjr'
        assert keyword(node, 'name') == keyword(node, 'executable'), (
            'the supervisor finds the others by node name (its plant/controller parameters)')
    use_sim_time = [v for d in ast.walk(tree) if isinstance(d, ast.Dict)
                    for k, v in zip(d.keys, d.values)
                    if isinstance(k, ast.Constant) and k.value == 'use_sim_time']
    assert use_sim_time, 'use_sim_time is not set'
    assert all(ast.literal_eval(v) is True for v in use_sim_time)


def test_parameters_file_is_the_installed_paper_yaml_or_the_config_argument(tree):
    text = ast.unparse(tree)
    assert "get_package_share_directory('fjr')" in text
    assert "'paper.yaml'" in text
    arguments = calls_named(tree, 'DeclareLaunchArgument')
    assert 'config' in {a.args[0].value for a in arguments}
    assert "LaunchConfiguration('config')" in text


def test_keeps_dds_on_this_host(tree):
    setters = calls_named(tree, 'SetEnvironmentVariable')
    assert [[ast.literal_eval(a) for a in s.args] for s in setters] == [
        ['ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST']]


def test_shuts_down_when_the_supervisor_exits(tree):
    handlers = calls_named(tree, 'OnProcessExit')
    assert handlers
    target = keyword(handlers[0], 'target_action')
    assert isinstance(target, ast.Name)
    dlcc = [n for n in ast.walk(tree) if isinstance(n, ast.Assign)
            and isinstance(n.value, ast.Call) and keyword(n.value, 'executable') == 'dlcc']
    assert [t.id for t in dlcc[0].targets] == [target.id]
    assert 'Shutdown' in ast.unparse(keyword(handlers[0], 'on_exit'))


def test_setup_py_installs_the_launch_files():
    setup = ast.parse((REPO / 'setup.py').read_text(encoding='utf-8'))
    text = ast.unparse(setup)
    assert "('share/' + package_name + '/launch', glob('launch/*.py'))" in text
    assert LAUNCH_FILE.match('launch/*.py')
