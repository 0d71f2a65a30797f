"""Load a robot description (URDF) and check that fjr can model it: a serial revolute chain.

Parsed with the standard library's xml.etree: fjr needs only joints, links, origins and inertials,
and must name the file, the joint or link and the allowed values in every error; urdf_parser_py
fills in defaults and reports problems on stderr instead, and would add a dependency to the core.

What fjr accepts (anything else raises UrdfError):
- one tree of links and joints with a single root (the base link);
- joints `revolute` or `continuous` (actuated) and `fixed`; no prismatic, floating or planar
  joint anywhere, no mimic joint, no axis of zero length (axes are normalized);
- every actuated joint on the path from the root to `tip_frame`, and at least one of them. A link
  may have several child joints only if at most one of them leads to an actuated joint: subtrees of
  fixed joints (camera or tool frames) may hang off anywhere; their inertia is lumped into the
  moving body they are fixed to, as adam and Pinocchio do;
- each moving link with an <inertial> has mass > 0 and a positive definite inertia tensor; the
  child link of an actuated joint must have one. Links without <inertial> on fixed joints are
  pure frames.
Joint limits, dynamics (damping, friction), visuals and collisions are not used by fjr.
"""

from dataclasses import dataclass, field
import math
from pathlib import Path
import xml.etree.ElementTree as ET

import numpy as np

from fjr_sim.limits import MAX_URDF_BYTES, InputFileError, read_bounded_text

ACTUATED = ('revolute', 'continuous')
KINDS = (*ACTUATED, 'fixed')


class UrdfError(ValueError):
    """A robot description fjr cannot model; the message names the file, element and the rule."""


@dataclass(frozen=True)
class Chain:
    """A validated serial arm: actuated joints root to tip, and where the payload sits."""

    # The URDF XML text (published on /robot_description); re-serialized with the defaults
    # adam needs written out if some were left implicit (_write_defaults), else as given.
    text: str = field(repr=False)
    name: str  # robot name
    joints: tuple  # actuated joint names, root to tip
    links: tuple  # child link of each actuated joint
    base_link: str  # root link
    tip_frame: str  # link that follows the path and carries the payload
    tip_link: str  # child link of the last actuated joint (fixed children are lumped into it)
    tip_offset: tuple  # tip_frame origin in tip_link's frame [m]
    tip_rotation: tuple  # tip_frame's axes in tip_link's frame: rotation matrix, rows (3 × 3)
    axes: tuple  # unit axis of each actuated joint, in its joint frame

    @property
    def n(self):
        """Number of actuated joints."""
        return len(self.joints)


def load_chain(path, tip_frame):
    """Read the URDF file at `path` and validate the chain from its root to link `tip_frame`.

    Refused before reading if `path` is not a regular file or holds more than MAX_URDF_BYTES.
    """
    path = Path(path)
    try:
        text = read_bounded_text(path, MAX_URDF_BYTES, 'robot description')
    except InputFileError as e:
        raise UrdfError(str(e)) from None
    except OSError as e:
        raise UrdfError(f'{path}: cannot read the robot description ({e.strerror})') from e
    return chain_from_text(text, tip_frame, str(path))


def chain_from_text(text, tip_frame, source='<text>'):
    """Validate the URDF XML `text` (named `source` in errors) as a chain ending at `tip_frame`."""
    try:
        robot = ET.fromstring(text, ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    except ET.ParseError as e:
        raise UrdfError(f'{source}: not well-formed XML ({e})') from e
    if robot.tag != 'robot':
        raise UrdfError(f'{source}: the root element is <{robot.tag}>, expected <robot>')
    _check_unique([_name(e, 'link', source) for e in robot.findall('link')], 'link', source)
    _check_unique([_name(e, 'joint', source) for e in robot.findall('joint')], 'joint', source)
    links = {e.get('name'): e for e in robot.findall('link')}
    joints = [_joint(e, links, source) for e in robot.findall('joint')]
    parent_of = {}
    for j in joints:
        if j['child'] in parent_of:
            first = parent_of[j['child']]['name']
            raise UrdfError(f'{source}: link {j["child"]!r} is the child of joints {first!r} and '
                            f'{j["name"]!r}; a URDF is a tree (one parent joint per link)')
        parent_of[j['child']] = j
    roots = sorted(set(links) - set(parent_of))
    if len(roots) != 1:
        raise UrdfError(f'{source}: expected one root link (a link that is the child of no '
                        f'joint), found {roots}')
    base = roots[0]
    _check_connected(base, links, joints, source)
    if tip_frame not in links:
        raise UrdfError(f'{source}: tip_frame {tip_frame!r} is not a link of the URDF; '
                        f'its links are {sorted(links)}')
    path = _path(base, tip_frame, parent_of)
    _check_serial(base, tip_frame, joints, path, source)
    actuated = [j for j in path if j['type'] in ACTUATED]
    if not actuated:
        raise UrdfError(f'{source}: no revolute or continuous joint between {base!r} and '
                        f'tip_frame {tip_frame!r}; fjr needs at least one actuated joint')
    _check_inertia(links, joints, actuated[0], source)
    last = path.index(actuated[-1])
    offset = np.eye(4)
    for j in path[last + 1:]:
        offset = offset @ j['origin']
    if _write_defaults(robot):
        text = ET.tostring(robot, encoding='unicode')
    return Chain(text=text, name=robot.get('name', ''), joints=tuple(j['name'] for j in actuated),
                 links=tuple(j['child'] for j in actuated), base_link=base, tip_frame=tip_frame,
                 tip_link=actuated[-1]['child'], tip_offset=tuple(float(x) for x in offset[:3, 3]),
                 tip_rotation=tuple(tuple(float(x) for x in row) for row in offset[:3, :3]),
                 axes=tuple(j['axis'] for j in actuated))


def _check_unique(names, tag, source):
    """Refuse <tag> elements that share a name, naming the names."""
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise UrdfError(f'{source}: {len(repeated)} name(s) given to more than one <{tag}>: '
                        f'{", ".join(map(repr, repeated))}; each <{tag}> needs its own name')


def _write_defaults(robot):
    """Write out the URDF defaults adam needs, in place; whether any was missing.

    An identity <origin> in every <joint> and <inertial> without one, and the default axis
    <axis xyz="1 0 0"/> in every actuated joint without one: adam 0.5 fails on their absence.
    """
    added = False
    for element in (*robot.findall('joint'), *robot.findall('link/inertial')):
        if element.find('origin') is None:
            element.insert(0, ET.Element('origin', xyz='0 0 0', rpy='0 0 0'))
            added = True
    for joint in robot.findall('joint'):
        if joint.get('type') in ACTUATED and joint.find('axis') is None:
            joint.append(ET.Element('axis', xyz='1 0 0'))
            added = True
    return added


def _name(element, tag, source):
    name = element.get('name')
    if not name:
        raise UrdfError(f'{source}: a <{tag}> has no name attribute')
    return name


def _joint(e, links, source):
    """The fields of one <joint> that fjr uses, checked."""
    name = _name(e, 'joint', source)
    kind = e.get('type')
    where = f'{source}: joint {name!r}'
    if kind not in KINDS:
        raise UrdfError(f'{where} is of type {kind!r}; fjr takes a serial chain of '
                        f'{" or ".join(ACTUATED)} joints (and fixed frames): one of {KINDS}')
    if e.find('mimic') is not None:
        raise UrdfError(f'{where} is a mimic joint; fjr drives every joint by its own motor')
    ends = {}
    for end in ('parent', 'child'):
        node = e.find(end)
        ends[end] = None if node is None else node.get('link')
        if ends[end] not in links:
            raise UrdfError(f'{where}: its {end} link {ends[end]!r} is not a <link> of the URDF')
    origin = e.find('origin')
    xyz = _floats(origin, 'xyz', where + ' origin')
    rpy = _floats(origin, 'rpy', where + ' origin')
    T = np.eye(4)
    T[:3, :3] = _rpy_matrix(rpy)
    T[:3, 3] = xyz
    axis = _floats(e.find('axis'), 'xyz', where + ' axis', default=(1.0, 0.0, 0.0))
    norm = math.sqrt(sum(a * a for a in axis))
    if kind in ACTUATED and not norm > 0.0:
        raise UrdfError(f'{where}: axis {axis} has zero length; give a nonzero direction')
    unit = tuple(a / norm for a in axis) if norm > 0.0 else axis
    return dict(name=name, type=kind, parent=ends['parent'], child=ends['child'], origin=T,
                axis=unit)


def _floats(element, attribute, where, default=(0.0, 0.0, 0.0)):
    """A 3-vector attribute (default when the element or attribute is absent), finite floats."""
    raw = None if element is None else element.get(attribute)
    if raw is None:
        return tuple(default)
    try:
        values = tuple(float(v) for v in raw.split())
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise UrdfError(f'{where}: {attribute}="{raw}" must be three finite numbers')
    return values


def _rpy_matrix(rpy):
    """Rotation Rz(yaw)·Ry(pitch)·Rx(roll) of a URDF origin's rpy [rad]."""
    (cr, cp, cy), (sr, sp, sy) = np.cos(rpy), np.sin(rpy)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _check_connected(base, links, joints, source):
    """Every link hangs below the root (so the joints form no loop)."""
    children = {}
    for j in joints:
        children.setdefault(j['parent'], []).append(j['child'])
    seen, stack = {base}, [base]
    while stack:
        for child in children.get(stack.pop(), ()):
            if child not in seen:
                seen.add(child)
                stack.append(child)
    if len(seen) != len(links):
        raise UrdfError(f'{source}: links {sorted(set(links) - seen)} are not connected to the '
                        f'root link {base!r} (or their joints form a loop)')


def _path(base, tip_frame, parent_of):
    """Joints from `base` to `tip_frame`, root first."""
    path, link = [], tip_frame
    while link != base:
        joint = parent_of[link]
        path.append(joint)
        link = joint['parent']
    return path[::-1]


def _check_serial(base, tip_frame, joints, path, source):
    """Every actuated joint is on the root-to-tip path; off it hang only fixed subtrees."""
    children = {}
    for j in joints:
        children.setdefault(j['parent'], []).append(j)

    def moves(joint):  # does the subtree below `joint` (itself included) hold an actuated joint?
        return joint['type'] in ACTUATED or any(moves(c) for c in children.get(joint['child'], ()))

    for link, below in children.items():
        movable = [j['name'] for j in below if moves(j)]
        if len(movable) > 1:
            raise UrdfError(f'{source}: link {link!r} branches into joints {movable}, which all '
                            'lead to revolute joints; fjr takes a serial chain (only fixed-joint '
                            'frames may branch off)')
    on_path = {j['name'] for j in path}
    for j in joints:
        if j['type'] in ACTUATED and j['name'] not in on_path:
            raise UrdfError(f'{source}: {j["type"]} joint {j["name"]!r} is not between the '
                            f'base link {base!r} and tip_frame {tip_frame!r}; every actuated '
                            'joint must be on that path (choose a tip_frame beyond it)')


def _check_inertia(links, joints, first, source):
    """Moving links: mass > 0 and a positive definite inertia; actuated children need both."""
    children = {}
    for j in joints:
        children.setdefault(j['parent'], []).append(j)
    stack = [first]
    while stack:
        joint = stack.pop()
        link = joint['child']
        inertial = links[link].find('inertial')
        if inertial is None:
            if joint['type'] in ACTUATED:
                raise UrdfError(f'{source}: link {link!r}, moved by joint {joint["name"]!r}, has '
                                'no <inertial>; a moving body needs mass > 0 kg and a positive '
                                'definite inertia')
        else:
            _check_body(inertial, f'{source}: link {link!r}')
        stack.extend(children.get(link, ()))


def _check_body(inertial, where):
    mass_element = inertial.find('mass')
    try:
        mass = float(mass_element.get('value'))
    except (AttributeError, TypeError, ValueError):
        raise UrdfError(f'{where}: <inertial> needs <mass value="..."/> in kg') from None
    if not (math.isfinite(mass) and mass > 0.0):
        raise UrdfError(f'{where}: mass = {mass} kg; a moving link needs a finite mass > 0 kg')
    node = inertial.find('inertia')
    names = ('ixx', 'ixy', 'ixz', 'iyy', 'iyz', 'izz')
    try:
        v = dict(zip(names, (float(node.get(k, 'nan')) for k in names)))
    except (AttributeError, ValueError):
        v = {}
    if len(v) != 6 or not all(math.isfinite(x) for x in v.values()):
        raise UrdfError(f'{where}: <inertia> needs finite {", ".join(names)} in kg·m²')
    tensor = np.array([[v['ixx'], v['ixy'], v['ixz']], [v['ixy'], v['iyy'], v['iyz']],
                       [v['ixz'], v['iyz'], v['izz']]])
    eig = np.linalg.eigvalsh(tensor)
    if not eig[0] > 0.0:
        raise UrdfError(f'{where}: inertia eigenvalues {", ".join(f"{e:.6g}" for e in eig)} '
                        'kg·m²; a moving link needs a positive definite inertia (all > 0)')
