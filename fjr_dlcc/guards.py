"""Whether a trial was run as the supervisor asked: its requests against what it saw (pure).

Each check returns a list of what differs, as text for the user ('' nothing): the parameters a
node has against those asked for, the values a node reports applying against those asked for,
parameter events no request of the supervisor explains, and /clock messages the plant did not
publish. A non-empty list makes the trial interfered: never a verdict.
"""

import math


def comparable(value):
    """A parameter value in one form for comparison: sequences as tuples, the rest as is."""
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return tuple(value.tolist() if hasattr(value, 'tolist') else value)
    return value


def _same(a, b):
    a, b = comparable(a), comparable(b)
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def parameter_differences(node, asked, got):
    """'<node>.<name>: asked A, has B' for each parameter of `asked` that `got` does not hold."""
    return [f'{node} parameter {name}: asked {comparable(value)!r}, has '
            f'{comparable(got[name]) if name in got else "(none)"!r}'
            for name, value in asked.items() if name not in got or not _same(value, got[name])]


def applied_differences(node, asked, reported):
    """'<node> applied <key> = R, asked A' for each key (texts) where `reported` differs."""
    return [f'{node} applied {key} = {reported.get(key, "(not reported)")}, asked {value}'
            for key, value in asked.items() if reported.get(key) != value]


def unexplained_changes(events, asked):
    """Parameter events of the nodes in `asked` ({node: {name: value}}) no request explains.

    `events` are (node, ((name, value), …)); a change explains itself if it sets the value the
    supervisor asked for. Events of other nodes are not looked at.
    """
    out = []
    for node, changes in events:
        if node not in asked:
            continue
        for name, value in changes:
            wanted = asked[node]
            if name not in wanted or not _same(wanted[name], value):
                out.append(f'{node} parameter {name} was set to {comparable(value)!r} by another '
                           'node')
    return out


def foreign_clocks(clocks_ns, period_ns, end_ns):
    """The /clock values [ns] the plant cannot have published in a trial ending at `end_ns`.

    The plant publishes sim times of its control samples, in order, up to the last one.
    """
    out, last = [], -1
    for ns in clocks_ns:
        if ns % period_ns or ns > end_ns or ns < last:
            out.append(ns)
        else:
            last = ns
    return out


class TrialError(RuntimeError):
    """The nodes did not carry a trial out (a fault: never a verdict)."""


class InterferedError(TrialError):
    """Another node acted on the study's nodes or topics during a trial."""


class TransientError(TrialError):
    """A message of the trial was lost in transport: a fresh handshake may run it again."""
