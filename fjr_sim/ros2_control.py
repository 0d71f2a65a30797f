"""ros2_control files for running fjr's controller against a real arm (docs/hardware.md).

    python -m fjr_sim.ros2_control --config config/planar3_vertical.yaml --out ros2_control/

writes, for the robot of the config (robot.urdf, or the planar arm of robot.l1 … m_ee):

- `<robot name>.ros2_control.urdf`: the robot's URDF text unchanged, then, before `</robot>`,
  one rotor (motor-side) joint per actuated joint and a `<ros2_control type="system">` block.
  The rotor of joint j is the continuous joint `j_rotor` (fjr's default `rotor_joints` name)
  from j's parent link, at j's origin and about j's axis, to the link `j_rotor_link`, which has
  no `<inertial>`: it adds no mass, so the arm's M(q), c and g read from this file are the
  original's. ros2_control needs it to be a URDF joint: its parser refuses a `<joint>` of the
  block that the URDF lacks or has fixed, and joint_state_broadcaster publishes only the URDF's
  movable joints by default. In the block every arm joint has an `effort` command interface
  and `position`, `velocity` state interfaces; every rotor joint the two state interfaces only.
  The hardware plugin is `mock_components/GenericSystem`, for a dry run of the wiring: the user
  replaces it with their driver's. Its `initial_value`s are the path's start q_d(0), the
  rotors at the same angles (springs unloaded), at rest; the mock holds them (it moves no joint
  under effort commands).
- `controllers.yaml`: controller_manager at `controller.rate_hz` (a whole number of Hz), a
  joint_state_broadcaster with its defaults (all state interfaces, URDF joints only: the arm's
  and the rotors'), and `effort_controller`, an effort_controllers/JointGroupEffortController
  over the arm's joints in chain order, which takes `[tau1 … taun]` on
  `/effort_controller/commands`. It is the forward_command_controller fixed to the effort
  interface; unlike a plain ForwardCommandController it writes 0 N·m to every joint when it is
  deactivated (by a switch, or by controller_manager after an update error) instead of leaving
  the last torque in the hardware's command interfaces.

fjr itself keeps reading the original URDF: fjr_sim.urdf refuses the generated one (a link
branching into two revolute joints), and this command refuses a robot.urdf that already has a
`<ros2_control>` block. Nothing is written unless every check passes; each file is written
atomically (fjr_sim.files). Exit code 0, or 2 on bad input.
"""

import argparse
import json
import math
from pathlib import Path
import re
import sys
import tempfile
import xml.etree.ElementTree as ET
from xml.sax.saxutils import quoteattr

from fjr_sim import files
from fjr_sim.params import ConfigError, load_config
from fjr_sim.path import PathError
from fjr_sim.reference import desired_path
from fjr_sim.robot import robot_chain
from fjr_sim.state import rotor_names
from fjr_sim.topics import COMMAND_TOPIC

HARDWARE_PLUGIN = 'mock_components/GenericSystem'  # dry run; replaced by the driver's plugin
BROADCASTER = 'joint_state_broadcaster'
BROADCASTER_TYPE = 'joint_state_broadcaster/JointStateBroadcaster'
EFFORT_CONTROLLER = 'effort_controller'  # takes /effort_controller/commands
EFFORT_CONTROLLER_TYPE = 'effort_controllers/JointGroupEffortController'
CONTROLLERS_FILE = 'controllers.yaml'
ROTOR_LINK_SUFFIX = '_link'
FILE_NAME = re.compile(r'[A-Za-z0-9_][A-Za-z0-9_.-]*')  # a robot name usable as a file name


class Ros2ControlError(ValueError):
    """A robot or configuration these files cannot be written for; the message says why."""


def update_rate(controller):
    """controller_manager's update_rate [Hz, int] from controller.rate_hz; refused unless whole."""
    rate = controller.rate_hz
    if rate != math.floor(rate):
        raise Ros2ControlError(
            f'controller.rate_hz = {rate!r} Hz is not a whole number of Hz; controller_manager '
            'takes its update_rate as an integer [Hz] (e.g. 1000, 500)')
    return int(rate)


def robot_name(chain):
    """The URDF's robot name, which names the files and the hardware; refused if unusable."""
    if not chain.name:
        raise Ros2ControlError(
            'the robot has no name (<robot name="...">): the URDF file written is named after '
            'it, and urdfdom, the parser ros2_control uses, refuses a robot without one')
    if not FILE_NAME.fullmatch(chain.name):
        raise Ros2ControlError(
            f'the robot name {chain.name!r} is not usable as a file name: use letters, digits, '
            "'_', '.' and '-' (not first)")
    return chain.name


def check_original(robot):
    """Refuse a robot.urdf that already has a <ros2_control> block (this command writes it)."""
    if robot.planar:
        return
    try:
        root = ET.fromstring(Path(robot.urdf).read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, ET.ParseError):
        return  # fjr_sim.urdf names the problem when the chain is read
    if root.find('ros2_control') is not None:
        raise Ros2ControlError(
            f'robot.urdf {robot.urdf} already has a <ros2_control> block (is it a file this '
            "command wrote?); give the arm's own URDF, without one: fjr reads that one, and "
            'this command adds the rotor joints and the block to it')


def initial_angles(config):
    """Path start q_d(0), one angle per joint in chain order [rad]."""
    try:
        return tuple(desired_path(config.path, config.robot).reference(0.0).q)
    except PathError as error:
        raise Ros2ControlError(f'path: {error}') from error


def _attributes(element, names):
    """` name="value"` for each of `names` the element has, as written in the original."""
    return ''.join(f' {n}={quoteattr(element.get(n))}' for n in names if n in element.attrib)


def rotor_joints_xml(chain):
    """URDF text of the rotor joints and their massless links, one per actuated joint."""
    root = ET.fromstring(chain.text)
    joints = {e.get('name'): e for e in root.findall('joint')}
    taken = set(joints) | {e.get('name') for e in root.findall('link')}
    parts = []
    for name, rotor in zip(chain.joints, rotor_names(chain.joints)):
        link = rotor + ROTOR_LINK_SUFFIX
        clash = [n for n in (rotor, link) if n in taken]
        if clash:
            raise Ros2ControlError(
                f'the URDF already has a joint or link named {clash[0]!r}, the name fjr gives '
                f'the rotor of joint {name!r}; rename it in the URDF')
        element = joints[name]
        parent = element.find('parent').get('link')
        origin, axis = element.find('origin'), element.find('axis')
        parts.append(
            f'  <joint name={quoteattr(rotor)} type="continuous">\n'
            f'    <parent link={quoteattr(parent)}/>\n'
            f'    <child link={quoteattr(link)}/>\n'
            + ('' if origin is None else f'    <origin{_attributes(origin, ("xyz", "rpy"))}/>\n')
            + ('' if axis is None else f'    <axis{_attributes(axis, ("xyz",))}/>\n')
            + '  </joint>\n'
            f'  <link name={quoteattr(link)}/>\n')
    return ''.join(parts)


def _state_interfaces(position):
    """Position and velocity state interfaces starting at `position` [rad], at rest."""
    return ''.join(f'      <state_interface name="{kind}">\n'
                   f'        <param name="initial_value">{value!r}</param>\n'
                   '      </state_interface>\n'
                   for kind, value in (('position', position), ('velocity', 0.0)))


def ros2_control_xml(chain, start):
    """The <ros2_control> block: effort commands on the arm, states on the arm and the rotors.

    `start` is q_d(0) per joint [rad], the mock's initial angles of each joint and its rotor.
    """
    block = [
        f'  <ros2_control name={quoteattr(chain.name)} type="system">\n',
        '    <hardware>\n'
        "      <!-- Dry run: ros2_control's mock hardware (it holds the initial values; effort\n"
        "           commands move nothing). Replace it with your driver's plugin: it must give\n"
        '           the link angles as the arm joints and the motor-side encoders, in link-side\n'
        '           units (through the gear), as the rotor joints, and stop applying torque\n'
        "           when commands stop coming (see fjr's docs/hardware.md). -->\n"
        f'      <plugin>{HARDWARE_PLUGIN}</plugin>\n'
        '    </hardware>\n']
    for name, angle in zip(chain.joints, start):
        block.append(f'    <joint name={quoteattr(name)}>\n'
                     '      <command_interface name="effort"/>\n'
                     f'{_state_interfaces(angle)}    </joint>\n')
    for rotor, angle in zip(rotor_names(chain.joints), start):
        block.append(f'    <joint name={quoteattr(rotor)}>\n'
                     f'{_state_interfaces(angle)}    </joint>\n')
    block.append('  </ros2_control>\n')
    return ''.join(block)


NOTE = ('  <!-- Added by python -m fjr_sim.ros2_control. Rotor (motor-side) joints: each turns\n'
        "       about its arm joint's axis from the same origin on the same parent link; their\n"
        "       links have no <inertial>, so the arm's dynamics are unchanged. ros2_control\n"
        '       and joint_state_broadcaster carry only movable URDF joints. fjr reads the\n'
        '       original URDF, without these. -->\n')


def ros2_control_urdf(config):
    """(file name, text) of the robot's URDF with rotor joints and a <ros2_control> block."""
    check_original(config.robot)
    chain = robot_chain(config.robot)
    name = robot_name(chain)
    additions = NOTE + rotor_joints_xml(chain) + ros2_control_xml(chain, initial_angles(config))
    end = chain.text.rfind('</robot>')
    text = chain.text[:end].rstrip() + '\n' + additions + chain.text[end:]
    if ET.fromstring(text).find('ros2_control') is None:  # '</robot>' was not the root's end
        raise Ros2ControlError('could not place the <ros2_control> block before the closing '
                               '</robot> of the URDF; remove what follows the root element')
    return f'{name}.ros2_control.urdf', text


def controllers_yaml(config):
    """controller_manager's parameters file: the broadcaster and the effort controller."""
    rate = update_rate(config.controller)
    joints = robot_chain(config.robot).joints
    return (
        '# ros2_control controllers for fjr, written by python -m fjr_sim.ros2_control.\n'
        f'#   ros2 run controller_manager ros2_control_node --ros-args --params-file '
        f'{CONTROLLERS_FILE}\n'
        'controller_manager:\n'
        '  ros__parameters:\n'
        f'    update_rate: {rate}  # [Hz], controller.rate_hz; one /joint_states per update\n'
        f'    {BROADCASTER}:\n'
        f'      type: {BROADCASTER_TYPE}\n'
        f'    {EFFORT_CONTROLLER}:\n'
        f'      type: {EFFORT_CONTROLLER_TYPE}\n'
        '\n'
        f'{BROADCASTER}:\n'
        '  ros__parameters:\n'
        "    # The default, written out: every state interface, of the URDF's movable joints\n"
        "    # (the arm joints and their rotor joints), in the URDF parser's order (by name).\n"
        '    use_urdf_to_filter: true\n'
        '\n'
        f'{EFFORT_CONTROLLER}:\n'
        '  ros__parameters:\n'
        f'    # {COMMAND_TOPIC} takes [tau1 ... taun] [N·m, link side] in this order.\n'
        f'    joints: {json.dumps(list(joints))}\n')


def prepare_folder(out):
    """Create the folder `out` if its parent exists, and prove it writable, or refuse naming it."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OSError(f'--out {out}: it is a file, not a folder')
    if not out.exists() and not out.parent.is_dir():
        raise OSError(f'--out {out}: its parent folder {out.parent} does not exist')
    try:
        out.mkdir(exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=out, prefix='.fjr-probe-'):
            pass
    except OSError as error:
        raise OSError(f'--out {out}: the folder is not writable '
                      f'({error.strerror or error})') from None


def write_files(config, out):
    """Write both files into the folder `out`; returns their paths. Refuses before writing."""
    urdf_name, urdf_text = ros2_control_urdf(config)
    yaml_text = controllers_yaml(config)
    prepare_folder(out)
    paths = (Path(out) / urdf_name, Path(out) / CONTROLLERS_FILE)
    for path, text in zip(paths, (urdf_text, yaml_text)):
        files.write_text(path, text)
    return paths


def main(argv=None):
    """Command line: write the two files; exit code 0, or 2 on bad input (nothing written)."""
    parser = argparse.ArgumentParser(prog='python -m fjr_sim.ros2_control', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', required=True,
                        help='ROS 2 parameters YAML of the robot (config/puma560.yaml)')
    parser.add_argument('--out', required=True,
                        help='folder for <robot name>.ros2_control.urdf and controllers.yaml '
                             '(created if its parent exists)')
    args = parser.parse_args(argv)
    try:
        config = load_config(args.config)
        paths = write_files(config, args.out)
    except (ConfigError, Ros2ControlError, OSError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    return 0


if __name__ == '__main__':
    sys.exit(main())
