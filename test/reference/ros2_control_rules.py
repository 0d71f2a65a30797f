"""What ROS 2 Jazzy's ros2_control accepts and publishes: checks on a URDF and a controllers file.

An independent reference for fjr_sim.ros2_control (it imports nothing of fjr), written from
reading these sources (snapshots of their `jazzy` branches; urdfdom from its default branch):

- RC: ros-controls/ros2_control 9ffbf97fd (4.46.0+17)
- RCS: ros-controls/ros2_controllers ed360c97d (4.42.1+1)
- UD: ros/urdfdom 9a1f5b41a (4.0.1+5) and ros/urdfdom_headers bde8d039c

Every rule names its file and function. Each `*_violations` function returns the broken rules
as messages `'<rule id> <source>: <what is wrong>'` (empty: all hold); `joint_states` says what
joint_state_broadcaster publishes. Rules that ros2_control does not enforce but that would make
fjr's files silently wrong (a misspelt parameter is ignored, not refused) are marked "fjr".
"""

import re
import xml.etree.ElementTree as ET

# RC hardware_interface/include/hardware_interface/types/hardware_interface_type_values.hpp
POSITION, VELOCITY, EFFORT = 'position', 'velocity', 'effort'
JOINT_STATE_FIELDS = (POSITION, VELOCITY, EFFORT)  # RCS JointStateBroadcaster::init_joint_data
# RC hardware_interface/mock_components_plugin_description.xml
HARDWARE_PLUGINS = ('mock_components/GenericSystem',)
# RC hardware_interface/src/resource_manager.cpp ResourceManager::load_and_initialize_components
HARDWARE_TYPES = ('actuator', 'sensor', 'system')
# RC component_parser.cpp parse_resource_from_xml: the only children of <ros2_control>
BLOCK_CHILDREN = ('hardware', 'properties', 'joint', 'sensor', 'gpio', 'transmission')
# UD urdf_parser/src/joint.cpp parseJoint: the joint types it knows
URDF_JOINT_TYPES = ('planar', 'floating', 'revolute', 'continuous', 'prismatic', 'fixed')

# Controller classes (RCS <package>/*plugin*.xml) and their parameter definitions
# (RCS <package>/src/*_parameters.yaml): name -> (type, default).
JSB = 'joint_state_broadcaster/JointStateBroadcaster'  # joint_state_plugin.xml
FCC = 'forward_command_controller/ForwardCommandController'  # forward_command_plugin.xml
JGEC = 'effort_controllers/JointGroupEffortController'  # effort_controllers_plugins.xml
JSB_PARAMETERS = {  # joint_state_broadcaster_parameters.yaml
    'use_local_topics': ('bool', False), 'joints': ('string_array', []),
    'extra_joints': ('string_array', []), 'interfaces': ('string_array', []),
    'map_interface_to_joint_state.position': ('string', POSITION),
    'map_interface_to_joint_state.velocity': ('string', VELOCITY),
    'map_interface_to_joint_state.effort': ('string', EFFORT),
    'use_urdf_to_filter': ('bool', True), 'frame_id': ('string', 'base_link'),
    'publish_dynamic_joint_states': ('bool', True)}
FCC_PARAMETERS = {  # forward_command_controller_parameters.yaml (JGEC inherits the class)
    'joints': ('string_array', []), 'interface_name': ('string', '')}
CONTROLLER_PARAMETERS = {JSB: JSB_PARAMETERS, FCC: FCC_PARAMETERS, JGEC: FCC_PARAMETERS}

SIZE = re.compile(r'[1-9][0-9]*')  # RC component_parser.cpp parse_size_attribute


def _text(element):
    return (element.text or '').strip() if element is not None else ''


def urdf_joints(root):
    """{joint name: type} of the URDF's <joint> elements (children of <robot>)."""
    return {j.get('name'): j.get('type') for j in root.findall('joint')}


def model_violations(root):
    """What urdfdom needs to build urdf::Model (ros2_control and JSB both call initString).

    M1 UD urdf_parser/src/model.cpp parseURDF: a <robot> root with a name; unique link and
    joint names. M2 UD joint.cpp parseJoint: a known type; a revolute joint has <limit>.
    M3 UD urdf_model/model.h ModelInterface::initTree: each joint's parent and child are links.
    """
    out = []
    if root.tag != 'robot':
        return [f'M1 model.cpp parseURDF: the root is <{root.tag}>, not <robot>']
    if root.get('name') is None:
        out.append('M1 model.cpp parseURDF: No name given for the robot.')
    links = [e.get('name') for e in root.findall('link')]
    joints = [e.get('name') for e in root.findall('joint')]
    for kind, names in (('link', links), ('joint', joints)):
        out += [f"M1 model.cpp parseURDF: {kind} '{n}' is not unique."
                for n in sorted({n for n in names if names.count(n) > 1})]
    for joint in root.findall('joint'):
        name, kind = joint.get('name'), joint.get('type')
        if kind not in URDF_JOINT_TYPES:
            out.append(f'M2 joint.cpp parseJoint: Joint [{name}] has no known type [{kind}]')
        if kind == 'revolute' and joint.find('limit') is None:
            out.append(f'M2 joint.cpp parseJoint: Joint [{name}] is of type REVOLUTE but it '
                       'does not specify limits')
        for end in ('parent', 'child'):
            link = joint.find(end)
            if link is None or link.get('link') not in links:
                out.append(f'M3 model.h initTree: {end} link of joint [{name}] not found')
    return out


def _interface(element, owner, out):
    """An interface's name, size, data type and initial value; rule breaks appended to out."""
    name = element.get('name')
    if name is None:  # RC component_parser.cpp parse_interfaces_from_xml (get_attribute_value)
        out.append(f"H7 component_parser.cpp parse_interfaces_from_xml: no attribute 'name' in "
                   f"'{element.tag}' tag of '{owner}'")
    size = element.get('size', '1').strip()
    if not SIZE.fullmatch(size):
        out.append(f'H7 component_parser.cpp parse_size_attribute: size "{size}" of {owner}/'
                   f'{name} is not a non-zero positive integer')
    params = _params(element, f'{owner}/{name}', out)
    data_type = element.get('data_type', 'double').strip()
    initial = params.get('initial_value')
    if initial is not None and data_type == 'double':
        try:  # RC hardware_interface/include/hardware_interface/handle.hpp Handle::Handle (stod)
            float(initial)
        except ValueError:
            out.append(f"H9 handle.hpp Handle: Invalid initial value : '{initial}' parsed for "
                       f'interface : {owner}/{name}')
    return {'name': name, 'data_type': data_type, 'initial_value': initial}


def _params(element, owner, out):
    """{name: text} of the <param> children; H6 RC parse_parameters_from_xml needs a name."""
    params = {}
    for param in element.findall('param'):
        if param.get('name') is None:
            out.append('H6 component_parser.cpp parse_parameters_from_xml: no parameter name '
                       f"attribute set in param tag for '{owner}'")
        else:
            params[param.get('name').strip()] = _text(param)
    return params


def hardware(root, out=None):
    """The <ros2_control> blocks as RC component_parser.cpp parse_resource_from_xml reads them.

    Each a dict: name, type, plugin, components (joints, sensors, gpios, each with its command
    and state interfaces). Rule breaks are appended to `out`.
    """
    out = [] if out is None else out
    blocks = []
    for block in root.findall('ros2_control'):
        info = {'name': block.get('name'), 'type': block.get('type'), 'plugin': None,
                'components': []}
        for attribute in ('name', 'type'):
            if info[attribute] is None:
                out.append(f"H2 component_parser.cpp parse_resource_from_xml: no attribute "
                           f"'{attribute}' in 'ros2_control' tag")
        for child in block:
            if child.tag is ET.Comment:
                continue
            if child.tag not in BLOCK_CHILDREN:
                out.append(f"H4 component_parser.cpp parse_resource_from_xml: invalid tag name "
                           f"'{child.tag}'")
            elif child.tag == 'hardware':
                plugin = child.find('plugin')
                if plugin is None:
                    out.append('H5 component_parser.cpp parse_resource_from_xml: Missing '
                               f"<plugin> tag of <hardware> element for '{info['name']}' in "
                               'your URDF.')
                info['plugin'] = _text(plugin)
                _params(child, info['name'], out)
            elif child.tag in ('joint', 'sensor', 'gpio'):
                name = child.get('name')
                if name is None:
                    out.append('H7 component_parser.cpp parse_component_from_xml: no attribute '
                               f"'name' in '{child.tag}' tag")
                _params(child, name, out)
                interfaces = {d: [_interface(e, name, out)
                                  for e in child.findall(f'{d}_interface')]
                              for d in ('command', 'state')}
                info['components'].append({'kind': child.tag, 'name': name,
                                           'mimic': child.get('mimic'), **interfaces})
        blocks.append(info)
    return blocks


def urdf_violations(text, plugins=HARDWARE_PLUGINS):
    """Every rule a URDF with <ros2_control> must meet to load in controller_manager.

    H1 RC component_parser.cpp parse_control_resources_from_urdf: well-formed XML, a <robot>
    root with at least one <ros2_control>. H2-H7, H9 above. H3 RC resource_manager.cpp
    ResourceManager::load_and_initialize_components: the type is actuator, sensor or system
    (any other is never loaded) and no two blocks share a name. H5 also: the plugin names a
    class pluginlib can load (RC resource_manager.cpp ResourceStorage::load_hardware,
    createUnmanagedInstance(hardware_plugin_name)); here one of `plugins`. H8 RC
    parse_control_resources_from_urdf: every <joint> of a block is a joint of the URDF and is
    not fixed; a URDF mimic joint not marked mimic="false" has no command interface; mimic="true"
    needs a URDF <mimic>. H10 RC resource_manager.cpp ResourceStorage::add_state_interface and
    add_command_interface: each `<component>/<interface>` is exported once.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as error:
        return [f'H1 component_parser.cpp parse_control_resources_from_urdf: invalid URDF '
                f'passed in to robot parser: {error}']
    if root.tag != 'robot':
        return ['H1 component_parser.cpp parse_control_resources_from_urdf: the robot tag is '
                'not root element in URDF']
    if root.find('ros2_control') is None:
        return ["H1 component_parser.cpp parse_control_resources_from_urdf: no 'ros2_control' "
                'tag found in the URDF']
    out = model_violations(root)
    blocks = hardware(root, out)
    names = [b['name'] for b in blocks]
    out += [f'H3 resource_manager.cpp load_and_initialize_components: Hardware name {n} is '
            'duplicated.' for n in sorted({n for n in names if names.count(n) > 1})]
    joints = urdf_joints(root)
    mimics = {j.get('name') for j in root.findall('joint') if j.find('mimic') is not None}
    exported = {'state': [], 'command': []}
    for block in blocks:
        if block['type'] not in HARDWARE_TYPES:
            out.append(f"H3 resource_manager.cpp load_and_initialize_components: type "
                       f"'{block['type']}' of '{block['name']}' is none of {HARDWARE_TYPES}")
        if block['plugin'] not in plugins:
            out.append(f"H5 resource_manager.cpp load_hardware: plugin {block['plugin']!r} of "
                       f"'{block['name']}' is not a known class ({', '.join(plugins)})")
        for part in block['components']:
            for direction in exported:
                exported[direction] += [f"{part['name']}/{i['name']}" for i in part[direction]]
            if part['kind'] != 'joint':
                continue
            name, mimic = part['name'], part['mimic']
            if name not in joints:
                out.append(f"H8 component_parser.cpp parse_control_resources_from_urdf: Joint "
                           f"'{name}' not found in URDF")
                continue
            if mimic == 'true' and name not in mimics:
                out.append(f"H8 parse_control_resources_from_urdf: Joint '{name}' has no mimic "
                           'information in the URDF')
            if name in mimics and mimic != 'false' and part['command']:
                out.append(f"H8 parse_control_resources_from_urdf: Joint '{name}' has mimic "
                           'attribute not set to false: Activated mimic joints cannot have '
                           'command interfaces.')
            if joints[name] == 'fixed':
                out.append(f"H8 component_parser.cpp parse_control_resources_from_urdf: Joint "
                           f"'{name}' is of type 'fixed'. Fixed joints do not make sense in "
                           'ros2_control.')
    for direction, keys in exported.items():
        out += [f'H10 resource_manager.cpp add_{direction}_interface: Tried to insert '
                f'{direction} interface with already existing key {k}'
                for k in sorted({k for k in keys if keys.count(k) > 1})]
    return out


def command_interfaces(text):
    """Every `<joint>/<interface>` command interface the hardware of the URDF exports."""
    blocks = hardware(ET.fromstring(text))
    return [f"{p['name']}/{i['name']}" for b in blocks for p in b['components']
            for i in p['command']]


def _parameter(params, name, definitions):
    """A parameter's value, or its default from the definition."""
    return params.get(name, definitions[name][1])


def joint_states(text, params=None):
    """What joint_state_broadcaster publishes on /joint_states for this URDF and its parameters.

    Returns [(joint name, {field: whether a state interface backs it})] in message order; the
    fields are position, velocity, effort (NaN where not backed: RCS joint_state_broadcaster.cpp
    init_joint_state_msg). J1 RCS JointStateBroadcaster::state_interface_configuration and
    use_all_available_interfaces: with `joints` or `interfaces` empty it takes every state
    interface the hardware exports (joints, sensors and gpios alike), else joints × interfaces.
    J2 init_joint_data: a component is a candidate when one of its double state interfaces,
    after map_interface_to_joint_state, is position, velocity or effort; with every interface,
    use_urdf_to_filter (default true) and the URDF read, only the URDF's joints that are not
    fixed are kept, in urdf::Model::joints_ order (a std::map: by name, UD urdf_model/model.h);
    otherwise in the order of the state interfaces. J3 init_joint_data: extra_joints follow.
    """
    params = dict(params or {})
    root = ET.fromstring(text)
    everything = (not _parameter(params, 'joints', JSB_PARAMETERS)
                  or not _parameter(params, 'interfaces', JSB_PARAMETERS))
    mapping = {}
    for field in JOINT_STATE_FIELDS:  # RCS on_configure get_map_interface_parameter
        if not everything and field in params['interfaces']:
            mapping[field] = field
        else:
            mapping[_parameter(params, f'map_interface_to_joint_state.{field}',
                               JSB_PARAMETERS)] = field
    exported = [(p['name'], i) for b in hardware(root) for p in b['components']
                for i in p['state']]
    if not everything:
        wanted = {f'{j}/{i}' for j in params['joints'] for i in params['interfaces']}
        exported = [(n, i) for n, i in exported if f"{n}/{i['name']}" in wanted]
    fields, order = {}, []
    for name, interface in exported:
        if interface['data_type'] != 'double':
            continue
        field = mapping.get(interface['name'], interface['name'])
        if field in JOINT_STATE_FIELDS:
            if name not in fields:
                order.append(name)
                fields[name] = set()
            fields[name].add(field)
    if everything and _parameter(params, 'use_urdf_to_filter', JSB_PARAMETERS):
        movable = sorted(n for n, kind in urdf_joints(root).items() if kind != 'fixed')
        order = [n for n in movable if n in fields]
    published = [(n, {f: f in fields[n] for f in JOINT_STATE_FIELDS}) for n in order]
    for extra in _parameter(params, 'extra_joints', JSB_PARAMETERS):
        if extra not in fields:
            published.append((extra, {f: True for f in JOINT_STATE_FIELDS}))
    return published


def state_topic(params=None):
    """RCS JointStateBroadcaster::on_configure: `joint_states`, `~/joint_states` if local."""
    local = _parameter(params or {}, 'use_local_topics', JSB_PARAMETERS)
    return '/joint_state_broadcaster/joint_states' if local else '/joint_states'


def command_topic(controller):
    """RCS forward_controllers_base.cpp ForwardControllersBase::on_configure: `~/commands`."""
    return f'/{controller}/commands'


def _type_ok(kind, value):
    """Whether `value` is of the parameter type `kind`.

    generate_parameter_library declares each parameter with its type; a value of another type
    is refused when the controller's ParamListener is made (its on_init fails).
    """
    if kind == 'bool':
        return isinstance(value, bool)
    if kind == 'string':
        return isinstance(value, str)
    if kind == 'string_array':
        return isinstance(value, list) and all(isinstance(v, str) for v in value)
    raise ValueError(f'no rule for parameter type {kind}')


def _flatten(params, prefix=''):
    """Nested parameter mappings as dotted names (ROS 2 parameters files nest them)."""
    flat = {}
    for key, value in params.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f'{prefix}{key}.'))
        else:
            flat[f'{prefix}{key}'] = value
    return flat


def controllers(document):
    """{controller name: (type, its own parameters)} declared to controller_manager."""
    manager = document['controller_manager']['ros__parameters']
    return {name: (value.get('type'), _flatten(document.get(name, {}).get('ros__parameters', {})))
            for name, value in manager.items() if isinstance(value, dict) and 'type' in value}


def controllers_violations(document, text):
    """Every rule a controllers file (a loaded YAML document) must meet with the URDF `text`.

    C1 RC controller_manager/src/controller_manager_parameters.yaml: update_rate is an int > 0.
    C2 RC controller_manager.cpp ControllerManager::load_controller: `<controller>.type` is a
    string naming a class of the controller plugins (RCS *plugin*.xml). C3 the parameters of
    each controller have their definition's type (RCS *_parameters.yaml); fjr: none undeclared
    (ros2_control ignores those without a word). F1 RCS forward_command_controller.cpp
    ForwardCommandController::read_parameters: joints and interface_name are not empty (JGEC
    sets interface_name to effort: effort_controllers/src/joint_group_effort_controller.cpp
    JointGroupEffortController::on_init). F2 RCS forward_controllers_base.cpp
    ForwardControllersBase::on_activate: every `<joint>/<interface_name>` is a command interface
    of the hardware ("Expected %zu command interfaces, got %zu").
    """
    out = []
    try:
        manager = document['controller_manager']['ros__parameters']
    except (KeyError, TypeError):
        return ['C1 controller_manager_parameters.yaml: no controller_manager: ros__parameters']
    rate = manager.get('update_rate', 100)
    if isinstance(rate, bool) or not isinstance(rate, int) or not rate > 0:
        out.append(f'C1 controller_manager_parameters.yaml: update_rate {rate!r} is not an '
                   'int > 0')
    available = command_interfaces(text)
    for name, (kind, params) in controllers(document).items():
        if kind not in CONTROLLER_PARAMETERS:
            out.append(f"C2 controller_manager.cpp load_controller: type {kind!r} of '{name}' "
                       f'is not a known controller class ({", ".join(CONTROLLER_PARAMETERS)})')
            continue
        definitions = CONTROLLER_PARAMETERS[kind]
        for key, value in params.items():
            if key not in definitions:
                out.append(f"C3 fjr: '{name}' parameter {key!r} is not declared by {kind}")
            elif not _type_ok(definitions[key][0], value):
                out.append(f"C3 *_parameters.yaml: '{name}' parameter {key!r} = {value!r} is "
                           f'not a {definitions[key][0]}')
        if kind in (FCC, JGEC):
            joints = params.get('joints', [])
            interface = EFFORT if kind == JGEC else params.get('interface_name', '')
            if not joints:
                out.append(f"F1 read_parameters: '{name}': 'joints' parameter was empty")
            if not interface:
                out.append(f"F1 read_parameters: '{name}': 'interface_name' parameter was empty")
            missing = [f'{j}/{interface}' for j in joints if f'{j}/{interface}' not in available]
            if interface and missing:
                out.append(f"F2 on_activate: '{name}' needs command interfaces "
                           f'{", ".join(missing)}, which the hardware does not export')
    return out

