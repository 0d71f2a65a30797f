"""tools/build_tf2_msgs.py's repair of the wheels' exported include paths, and its inputs.

Reference: the text of an export file as the ROS wheels ship it (their builder's Python under
/opt/python/cp311-cp311), written into tmp_path; the vendored definitions against their package
manifest. The build itself runs in run.sh; test_live_tf checks its result (the type hash).
"""

import importlib.util
from pathlib import Path
import xml.etree.ElementTree as ET

import pytest

REPO = Path(__file__).resolve().parent.parent
WHEEL_EXPORT = """\
set_target_properties(std_msgs::std_msgs__rosidl_generator_py PROPERTIES
  INTERFACE_INCLUDE_DIRECTORIES "/opt/python/cp311-cp311/include/python3.11;\
/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"
  INTERFACE_LINK_LIBRARIES "std_msgs::std_msgs__rosidl_generator_c"
)
"""


@pytest.fixture(scope='module')
def build():
    """tools/build_tf2_msgs.py as a module (tools/ is not a package)."""
    spec = importlib.util.spec_from_file_location('build_tf2_msgs',
                                                  REPO / 'tools' / 'build_tf2_msgs.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def export_file(prefix, text=WHEEL_EXPORT):
    """A pyExport CMake file under `prefix` as the wheels install it."""
    name = 'export_std_msgs__rosidl_generator_pyExport.cmake'
    path = prefix / 'share' / 'std_msgs' / 'cmake' / name
    path.parent.mkdir(parents=True)
    path.write_text(text, encoding='utf-8')
    return path


def test_the_builders_includes_become_this_interpreters(build, tmp_path):
    python, numpy = tmp_path / 'py' / 'include', tmp_path / 'np' / 'include'
    path = export_file(tmp_path / 'venv')
    assert build.fix_exported_includes(tmp_path / 'venv', str(python), str(numpy)) == [path]
    text = path.read_text(encoding='utf-8')
    assert f'INTERFACE_INCLUDE_DIRECTORIES "{python};{numpy}"' in text
    assert '/opt/python' not in text
    assert text.replace(f'{python};{numpy}', 'X') == WHEEL_EXPORT.replace(
        '/opt/python/cp311-cp311/include/python3.11;/opt/python/cp311-cp311/lib/python3.11/'
        'site-packages/numpy/_core/include', 'X')


def test_existing_include_directories_are_kept_so_a_second_run_changes_nothing(build,
                                                                              tmp_path):
    python, numpy = tmp_path / 'py', tmp_path / 'np'
    python.mkdir()
    numpy.mkdir()
    path = export_file(tmp_path / 'venv')
    build.fix_exported_includes(tmp_path / 'venv', str(python), str(numpy))
    fixed = path.read_text(encoding='utf-8')
    assert build.fix_exported_includes(tmp_path / 'venv', str(python), str(numpy)) == []
    assert path.read_text(encoding='utf-8') == fixed


def test_an_unknown_missing_include_directory_is_named(build, tmp_path):
    export_file(tmp_path / 'venv', WHEEL_EXPORT.replace('numpy/_core/include', 'elsewhere'))
    with pytest.raises(build.BuildError, match=r"'/opt/python/.*/elsewhere' does not exist"):
        build.fix_exported_includes(tmp_path / 'venv', 'py', 'np')


def test_the_vendored_package_is_tf2_msgs_of_jazzy_with_its_four_interfaces():
    """package.xml 0.36.4 (BSD), the CMakeLists' interfaces present, colcon's crawl kept out."""
    package = REPO / 'vendor' / 'tf2_msgs'
    manifest = ET.parse(package / 'package.xml').getroot()
    assert (manifest.findtext('name'), manifest.findtext('version'),
            manifest.findtext('license')) == ('tf2_msgs', '0.36.4', 'BSD')
    interfaces = ['msg/TF2Error.msg', 'msg/TFMessage.msg', 'srv/FrameGraph.srv',
                  'action/LookupTransform.action']
    cmake = (package / 'CMakeLists.txt').read_text(encoding='utf-8')
    assert all(f'"{name}"' in cmake and (package / name).is_file() for name in interfaces)
    assert (package / 'msg' / 'TFMessage.msg').read_text() == (
        'geometry_msgs/TransformStamped[] transforms\n')
    assert 'BSD 3-Clause License' in (package / 'LICENSE').read_text(encoding='utf-8')
    assert (REPO / 'vendor' / 'COLCON_IGNORE').is_file()
