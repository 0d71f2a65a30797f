"""Shared fixtures. DDS stays on this host in every test process (set before rclpy can load)."""

import os
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

import pytest
from ros_fixtures import ros_domain_id, ros_env, ros_nodes, ros_probe, ros_workspace  # noqa: F401

from fjr_sim.params import load_config

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = REPO / 'config' / 'paper.yaml'


@pytest.fixture(scope='session')
def paper_config():
    """The default robot, path, controller and study of config/paper.yaml."""
    return load_config(PAPER_YAML)
