"""The pure core does not load ROS (STYLE.md habit 1: only */node.py and entry points do).

Reference: sys.modules of a fresh interpreter after importing every module of fjr_sim,
fjr_controller and fjr_dlcc that pkgutil finds (so new modules are covered without editing this
file), except those whose name contains 'node' or 'launch' (the ROS entry points); fjr_ros, the
plumbing those nodes share, is not among the packages probed.
"""

import json
import os
from pathlib import Path
import subprocess
import sys

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ('fjr_sim', 'fjr_controller', 'fjr_dlcc')
ROS_MODULES = ('rclpy', 'rosidl_runtime_py', 'sensor_msgs', 'std_msgs', 'rosgraph_msgs',
               'std_srvs', 'builtin_interfaces', 'rcl_interfaces', 'diagnostic_msgs',
               'geometry_msgs', 'visualization_msgs', 'tf2_msgs')
ROS_SIDE = ('node', 'launch')  # parts of the names of the modules that use ROS

# Imports each module in turn and reports which ROS modules appeared after it (its culprits).
PROBE = r"""
import importlib, json, pkgutil, sys
packages, ros, ros_side = (a.split(',') for a in sys.argv[1:4])
def loaded():
    return sorted(m for m in sys.modules if m.split('.')[0] in ros)
report = {'modules': [], 'culprits': {}}
for package in packages:
    pkg = importlib.import_module(package)
    names = [package] + [m.name for m in pkgutil.walk_packages(pkg.__path__, package + '.')]
    for name in names:
        if any(part in name for part in ros_side):
            continue
        before = set(loaded())
        importlib.import_module(name)
        report['modules'].append(name)
        new = sorted(set(loaded()) - before)
        if new:
            report['culprits'][name] = new
report['loaded'] = loaded()
print(json.dumps(report))
"""


@pytest.fixture(scope='module')
def report():
    """What a fresh interpreter loads when importing the pure modules."""
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONPATH=str(REPO))
    lists = (','.join(names) for names in (PACKAGES, ROS_MODULES, ROS_SIDE))
    result = subprocess.run(
        [sys.executable, '-c', PROBE, *lists],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout.strip().splitlines()[-1])


def test_modules_are_discovered(report):
    """The probe finds the core modules (it is not vacuous) and skips the ROS-side modules."""
    modules = set(report['modules'])
    for name in ('fjr_sim.arm', 'fjr_sim.robot', 'fjr_sim.plant_step', 'fjr_sim.replay',
                 'fjr_controller.laws', 'fjr_controller.laws.link_fl', 'fjr_controller.engine',
                 'fjr_controller.trial', 'fjr_dlcc.report'):
        assert name in modules
    assert not any(part in m for m in modules for part in ROS_SIDE)


def test_pure_modules_do_not_import_rclpy(report):
    """Importing every pure module leaves rclpy out of sys.modules."""
    rclpy = {m: new for m, new in report['culprits'].items() if 'rclpy' in new}
    assert 'rclpy' not in report['loaded'], f'rclpy loaded by: {rclpy}'


def test_pure_modules_do_not_import_ros_messages(report):
    """Nor any ROS message or interface package (STYLE.md habit 1: message types in nodes only)."""
    assert not report['loaded'], f'loaded {report["loaded"]}, by: {report["culprits"]}'
