"""The one state layout of fjr, for an arm of n elastic joints.

    x = [q1..qn, th1..thn, dq1..dqn, dth1..dthn]          length 4n

fjr name   meaning                                       paper (eq. 18, n = 2)
q_i        link angle of joint i, relative to its parent [rad]   X1 = q1, X3 = q2
th_i       rotor angle of joint i, link side of the gear [rad]   X5 = θ1, X7 = θ2
dq_i       link angular speed [rad/s]                            X2, X4
dth_i      rotor angular speed [rad/s]                           X6, X8

On /joint_states a link joint is named as in the URDF and its rotor `<joint>_rotor`.
"""

from collections import Counter, OrderedDict

import numpy as np

GROUPS = ('q', 'th', 'dq', 'dth')
ROTOR_SUFFIX = '_rotor'


def state_names(n):
    """Column names q1..qn, th1..thn, dq1..dqn, dth1..dthn."""
    return tuple(f'{group}{i}' for group in GROUPS for i in range(1, n + 1))


def state_slices(n):
    """(q, th, dq, dth) slices of the 4n-vector state."""
    return tuple(slice(k * n, (k + 1) * n) for k in range(4))


def _group(x, k):
    """Group k of the layout in x: a state (4n), states (rows × 4n) or a CasADi column."""
    if hasattr(x, 'sparsity'):  # a CasADi expression: the 4n rows of a column
        n = x.shape[0] // 4
        return x[k * n:(k + 1) * n]
    x = np.asarray(x)
    n = x.shape[-1] // 4
    return x[..., k * n:(k + 1) * n]


def link_angles(x):
    """Q of a state, of states (rows) or of a CasADi column [rad]."""
    return _group(x, 0)


def rotor_angles(x):
    """θ [rad]."""
    return _group(x, 1)


def link_speeds(x):
    """q̇ [rad/s]."""
    return _group(x, 2)


def rotor_speeds(x):
    """θ̇ [rad/s]."""
    return _group(x, 3)


def rotor_names(joints):
    """Joint-state names of the rotors of `joints`."""
    return tuple(f'{name}{ROTOR_SUFFIX}' for name in joints)


def joint_state_names(joints):
    """The names a plant publishes on /joint_states: the links, then their rotors."""
    return (*joints, *rotor_names(joints))


class JointNameError(KeyError):
    """A joint-state message lacks a joint the state needs, or names a joint twice."""

    def __str__(self):
        """The message itself (KeyError would show its repr)."""
        return str(self.args[0])


def joint_indices(names, joints, rotors=()):
    """Indices of q1..qn, th1..thn in a joint-state message's `names` (looked up by name).

    `rotors` names the rotor joints (in the order of `joints`); empty: `<joint>_rotor`.
    A message that names a joint more than once is refused: its state would be ambiguous.
    """
    names = tuple(names)
    index = {name: i for i, name in enumerate(names)}
    if len(index) != len(names):
        repeated = sorted(name for name, count in Counter(names).items() if count > 1)
        raise JointNameError(f'joint state names {", ".join(repeated)} more than once (each '
                             'joint needs one name, one position and one velocity)')
    wanted = (*joints, *(rotors or rotor_names(joints)))
    missing = [n for n in wanted if n not in index]
    if missing:
        raise JointNameError(f'joint state lacks {", ".join(missing)} (has '
                             f'{", ".join(names) or "no names"})')
    return tuple(index[n] for n in wanted)


ORDERS_KEPT = 8  # joint-name orders a JointOrders keeps the indices of [-]


class JointOrders:
    """joint_indices of the last ORDERS_KEPT name orders seen; the least recently used dropped.

    A driver publishes its joints in one order, and a few publishers a few orders: each is
    looked up once. A stream of new orders costs a lookup each, never more memory.
    """

    def __init__(self, joints, rotors=(), kept=ORDERS_KEPT):
        self.joints, self.rotors, self.kept = tuple(joints), tuple(rotors), kept
        self._orders = OrderedDict()

    def __len__(self):
        """Orders kept now."""
        return len(self._orders)

    def indices(self, names):
        """joint_indices(names, joints, rotors), from the kept orders when `names` is one."""
        names = tuple(names)
        found = self._orders.get(names)
        if found is None:
            found = self._orders[names] = joint_indices(names, self.joints, self.rotors)
            if len(self._orders) > self.kept:
                self._orders.popitem(last=False)
        else:
            self._orders.move_to_end(names)
        return found


def state_from_joints(indices, position, velocity):
    """State tuple from joint-state position [rad] and velocity [rad/s] arrays at `indices`."""
    return (*(position[i] for i in indices), *(velocity[i] for i in indices))
