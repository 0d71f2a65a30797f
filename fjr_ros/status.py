"""diagnostic_msgs statuses from and to key-value mappings (fjr_sim.protocol's statuses)."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Header

from fjr_sim.protocol import text

OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


def status_array(stamp, name, level, message, hardware_id, values):
    """A DiagnosticArray of one status; `values` a mapping, each value as protocol.text."""
    status = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=text(v)) for k, v in values.items()])
    return DiagnosticArray(header=Header(stamp=stamp), status=[status])


def values_of(status):
    """{key: value} of a DiagnosticStatus."""
    return {kv.key: kv.value for kv in status.values}
