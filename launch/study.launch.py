"""The DLCC study over ROS 2: plant, controller and supervisor from package fjr.

    ros2 launch fjr study.launch.py
    ros2 launch fjr study.launch.py config:=/path/to/params.yaml
    ros2 launch fjr study.launch.py fresh:=true    # start over instead of resuming the study

Needs a full ROS 2 install (ros2cli, launch, launch_ros). The three nodes read the same
parameters file (default: the installed share/fjr/config/paper.yaml) and run on simulated time;
DDS discovery stays on this host unless ROS_AUTOMATIC_DISCOVERY_RANGE is already set. When the
supervisor (dlcc) exits, the launch shuts down. Without `launch` installed,
`python -m fjr_dlcc.launch_study` does the same (that is what `bash run.sh study` runs).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    RegisterEventHandler,
    SetEnvironmentVariable,
)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue


def generate_launch_description():
    """Plant, controller and dlcc nodes on one parameters file; shut down when dlcc exits."""
    default_config = os.path.join(get_package_share_directory('fjr'), 'config', 'paper.yaml')
    config = LaunchConfiguration('config')
    parameters = [config, {'use_sim_time': True}]
    plant = Node(package='fjr', executable='plant', name='plant', output='screen',
                 parameters=parameters)
    controller = Node(package='fjr', executable='controller', name='controller',
                      output='screen', parameters=parameters)
    dlcc = Node(package='fjr', executable='dlcc', name='dlcc', output='screen',
                parameters=[*parameters, {
                    'out': ParameterValue(LaunchConfiguration('out'), value_type=str),
                    'bags': ParameterValue(LaunchConfiguration('bags'), value_type=str),
                    'fresh': ParameterValue(LaunchConfiguration('fresh'), value_type=bool)}])
    actions = [
        DeclareLaunchArgument('config', default_value=default_config,
                              description='ROS 2 parameters file for all three nodes'),
        DeclareLaunchArgument('out', default_value='',
                              description='report folder (empty: results/<study.name>)'),
        DeclareLaunchArgument('bags', default_value='bags',
                              description='recordings root: <bags>/<study.name>/<trial>/'),
        DeclareLaunchArgument('fresh', default_value='false',
                              description="true: remove the study's recordings first instead "
                                          'of reusing the complete ones'),
    ]
    if 'ROS_AUTOMATIC_DISCOVERY_RANGE' not in os.environ:  # DDS stays on this host
        actions.append(SetEnvironmentVariable('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST'))
    actions += [
        plant,
        controller,
        dlcc,
        RegisterEventHandler(OnProcessExit(
            target_action=dlcc,
            on_exit=[EmitEvent(event=Shutdown(reason='the DLCC study has ended'))])),
    ]
    return LaunchDescription(actions)
