"""The floor under a controller here: every state answered at once by a C thread (bench/c_echo.c).

    python bench/c_echo.py --seconds 20 --joints 2 --period-ns 1000000   # prints JSON

Run by bench/hardware_timing.py --echo against the emulated arm, beside fjr's controller, in
the same ROS domain and workspace environment. A node of this process subscribes /joint_states
(fjr's RELIABLE, as the controller) and publishes /effort_controller/commands (STREAM, as the
controller on a real arm); the C thread answers each state with n zero torques, with no
interpreter and no law. hardware_timing.py starts this process as the launcher starts the
controller, all of it under SCHED_FIFO where allowed: with only the C thread real-time, the
middleware's threads were delayed (transport p99 0.44–0.54 ms against 0.09–0.11). The
figures are the controller timing's (fjr_controller.timing: latency, arrival, processing, sent,
transport, handoff, the share not answered within the period), from its records after the
first WARMUP states.
"""

import argparse
import ctypes
import json
import os
from pathlib import Path
import sys
import time

import numpy as np

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')  # before rclpy can load
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fjr_ros.cdr import encode_float64_multi_array
from fjr_ros.qos import RELIABLE, STREAM
from fjr_sim.compiled import c_library
from fjr_sim.realtime import PRIORITY
from fjr_sim.timed_sender import rcl_flags
from fjr_sim.topics import COMMAND_TOPIC, STATE_TOPIC

SOURCE = Path(__file__).with_name('c_echo.c')
FIELDS = 5  # stamp, written, delivered, received, published (FIELDS in c_echo.c)
WARMUP = 1000  # states before the figures start (the start-up's)


def _library():
    lib = c_library('fjr_c_echo', SOURCE.read_text(), (*rcl_flags(), '-lrmw'))
    if lib is None:
        raise SystemExit('bench/c_echo.py needs a C compiler')
    lib.fjr_echo_new.restype = ctypes.c_void_p
    lib.fjr_echo_new.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                 ctypes.c_char_p, ctypes.c_size_t, ctypes.c_int64, ctypes.c_int]
    lib.fjr_echo_realtime.argtypes = [ctypes.c_void_p]
    lib.fjr_echo_count.restype = ctypes.c_int64
    lib.fjr_echo_count.argtypes = [ctypes.c_void_p]
    lib.fjr_echo_stop.restype = ctypes.POINTER(ctypes.c_int64)
    lib.fjr_echo_stop.argtypes = [ctypes.c_void_p]
    lib.fjr_echo_free.argtypes = [ctypes.c_void_p]
    return lib


def figures(records, period_ns):
    """The timing figures of records (k × FIELDS [ns]), as fjr_controller.timing names them."""
    stamp, written, delivered, received, published = records.T
    parts = {'latency': published - stamp, 'arrival': received - stamp,
             'processing': published - received, 'sent': written - stamp,
             'transport': delivered - written, 'handoff': received - delivered}
    out = {'states': len(records), 'rate_hz': (len(records) - 1) / (stamp[-1] - stamp[0]) * 1e9,
           'realtime': None}
    for name, ns in parts.items():
        for q in (50, 99):
            out[f'{name}_p{q}_ms'] = float(np.percentile(ns, q, method='inverted_cdf')) / 1e6
    out['latency_max_ms'] = float(parts['latency'].max()) / 1e6
    out['unanswered_share'] = float(np.mean(parts['latency'] > period_ns))
    return out


def main(argv=None):
    """Answer states for --seconds after WARMUP; print the figures as JSON."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seconds', type=float, default=20.0)
    parser.add_argument('--joints', type=int, default=2)
    parser.add_argument('--period-ns', type=int, default=1_000_000)
    args = parser.parse_args(argv)
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    lib = _library()
    rclpy.init()
    node = rclpy.create_node('c_echo')
    subscription = node.create_subscription(JointState, STATE_TOPIC, lambda _: None, RELIABLE,
                                            raw=True)
    publisher = node.create_publisher(Float64MultiArray, COMMAND_TOPIC, STREAM)
    n = args.joints
    command = encode_float64_multi_array([0.0] * n, (('c_echo', n, n),))
    capacity = WARMUP + round(args.seconds * 2e9 / args.period_ns)
    echo = lib.fjr_echo_new(node.context.handle.pointer, subscription.handle.pointer,
                            publisher.handle.pointer, command, len(command), capacity,
                            PRIORITY)
    if not echo:
        raise SystemExit('the echo could not start')
    try:
        deadline = time.monotonic() + 120.0
        while lib.fjr_echo_count(echo) < WARMUP:
            if time.monotonic() > deadline:
                raise SystemExit(f'no {WARMUP} states on {STATE_TOPIC} within 120 s')
            time.sleep(0.05)
        first = lib.fjr_echo_count(echo)
        time.sleep(args.seconds)  # the measurement's span, not a wait for an event
        realtime = bool(lib.fjr_echo_realtime(echo))
    finally:
        records = lib.fjr_echo_stop(echo)
    count = lib.fjr_echo_count(echo)
    rows = np.ctypeslib.as_array(records, shape=(count * FIELDS,)).reshape(count, FIELDS)
    result = {**figures(rows[first:].copy(), args.period_ns), 'realtime': realtime}
    lib.fjr_echo_free(echo)
    node.destroy_node()
    rclpy.try_shutdown()
    print(json.dumps(result))
    return 0


if __name__ == '__main__':
    sys.exit(main())
