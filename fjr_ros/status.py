"""diagnostic_msgs statuses from key-value mappings (fjr_sim.protocol's statuses), as CDR.

A node publishes the bytes (rclpy publishes bytes as they are): a controller's timing status
encoded here (fjr_ros.cdr) and published took 49 µs, against 84 µs as rclpy's DiagnosticArray
with its KeyValues (bench/message_cost.py), time a node's loop or its executor holds the
interpreter for.
"""

from fjr_ros.cdr import ERROR, OK, WARN, DiagnosticStatus, encode_diagnostic_array
from fjr_sim.protocol import text

__all__ = ('ERROR', 'OK', 'WARN', 'status_array')  # the levels are fjr_ros.cdr's


def status_array(stamp_ns, name, level, message, hardware_id, values):
    """A DiagnosticArray of one status as CDR; `values` a mapping, each value as protocol.text."""
    status = DiagnosticStatus(level, name, message, hardware_id,
                              tuple((k, text(v)) for k, v in values.items()))
    return encode_diagnostic_array(stamp_ns, [status])
