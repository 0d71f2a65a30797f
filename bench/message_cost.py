"""What one /joint_states message costs in Python: rclpy's message against fjr's CDR bytes.

    python bench/message_cost.py              # 5000 messages per figure
    python bench/message_cost.py --count 20000

In one process and one private ROS domain (DDS on this host), side by side:
* publishing: a JointState filled and published by rclpy, against the same state encoded by
  fjr_ros.cdr.encode_joint_state and published as bytes (what the plant node does);
* taking: a published state taken by a subscription as an rclpy message (rclpy deserializes
  it), against taken as bytes and decoded by fjr_ros.cdr.decode_joint_state (what the
  controller node does). Each take waits for its own message, so it includes the delivery.
The arm is config/paper.yaml's: two joints and their rotors, positions, velocities, efforts.
* a status: the controller's timing status (its values after 20,000 states, fjr_controller
  .timing) built as rclpy's DiagnosticArray with its KeyValues and published, against encoded
  by fjr_ros.status.status_array and published as bytes (what every fjr node does).
"""

import argparse
import os
from pathlib import Path
import sys
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # before rclpy can load
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fjr_controller.timing import Timing
from fjr_ros.cdr import decode_joint_state, encode_joint_state
from fjr_ros.status import status_array
from fjr_sim.protocol import text

NAMES = ('joint1', 'joint2', 'joint1_rotor', 'joint2_rotor')


def per_message_us(count, action):
    """Mean wall time of `action(k)` over k < count [µs]."""
    start = time.perf_counter_ns()
    for k in range(count):
        action(k)
    return (time.perf_counter_ns() - start) / count / 1e3


def timing_values():
    """A controller's timing status values after 20,000 states answered (fjr_controller.timing)."""
    timing = Timing(1_000_000)
    for k in range(20_000):
        stamp = k * 1_000_000
        timing.state(stamp)
        timing.answered_state(stamp, stamp + 120_000, stamp + 290_000, stamp + 25_000,
                              stamp + 85_000)
    return {'event': 'timing', 'tag': '/controller#0123abcd.1', 'final': False,
            **timing.summary(), 'clamped_commands': 0}


def main(argv=None):
    """Print the per-message costs and their ratios."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--count', type=int, default=5000, help='messages per figure')
    parser.add_argument('--domain', type=int, default=150 + os.getpid() % 80)
    args = parser.parse_args(argv)

    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    import rclpy
    from rclpy.context import Context
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header

    context = Context()
    rclpy.init(context=context, domain_id=args.domain)
    node = rclpy.create_node('fjr_message_cost', context=context)
    try:
        as_message = node.create_subscription(JointState, '/bench_states', lambda m: None, 10)
        as_bytes = node.create_subscription(JointState, '/bench_bytes', lambda m: None, 10,
                                            raw=True)
        message_pub = node.create_publisher(JointState, '/bench_states', 10)
        bytes_pub = node.create_publisher(JointState, '/bench_bytes', 10)
        x = [0.1, 0.2, 0.3, 0.4, 0.01, 0.02, 0.03, 0.04]
        message = JointState(name=list(NAMES))

        def publish_message(k):
            message.header.stamp.nanosec = k
            message.position, message.velocity = x[:4], x[4:]
            message.effort = [0.0] * 4
            message_pub.publish(message)

        def publish_bytes(k, publisher=bytes_pub):
            publisher.publish(encode_joint_state(k, NAMES, x[:4], x[4:], [0.0] * 4))

        def round_trip(publisher, subscription, raw, decode):
            """Publish the bytes of state k on `publisher`, take it from `subscription`."""
            def act(k):
                publish_bytes(k, publisher)
                deadline = time.monotonic() + 5.0
                while (taken := subscription.handle.take_message(JointState, raw)) is None:
                    if time.monotonic() > deadline:
                        raise RuntimeError(f'state {k} did not arrive within 5 s')
                decode(taken[0])
            return act

        status_pub = node.create_publisher(DiagnosticArray, '/bench_diagnostics', 10)
        values = timing_values()

        def status_message(k):  # as fjr_ros.status built it before
            stamp = node.get_clock().now().to_msg()
            status = DiagnosticStatus(level=DiagnosticStatus.OK, name='fjr/controller',
                                      message='timing', hardware_id='fjr_controller',
                                      values=[KeyValue(key=key, value=text(value))
                                              for key, value in values.items()])
            status_pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=[status]))

        def status_bytes(k):
            status_pub.publish(status_array(node.get_clock().now().nanoseconds,
                                            'fjr/controller', 0, 'timing', 'fjr_controller',
                                            values))

        deadline = time.monotonic() + 10.0  # both subscriptions matched
        while (message_pub.get_subscription_count() < 1 or bytes_pub.get_subscription_count() < 1
               ) and time.monotonic() < deadline:
            time.sleep(0.01)
        figures = {
            'publish': (per_message_us(args.count, publish_message),
                        per_message_us(args.count, publish_bytes)),
            'publish bytes, then take': (
                per_message_us(args.count, round_trip(message_pub, as_message, False,
                                                      lambda m: (m.name, m.position))),
                per_message_us(args.count, round_trip(bytes_pub, as_bytes, True,
                                                      decode_joint_state))),
            'a timing status, built and published': (per_message_us(args.count, status_message),
                                                     per_message_us(args.count, status_bytes)),
        }
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    print(f'\none message, mean of {args.count} [µs]')
    print('| figure | rclpy message | fjr CDR bytes | ratio |')
    print('|---|---:|---:|---:|')
    for figure, (rclpy_us, cdr_us) in figures.items():
        print(f'| {figure} | {rclpy_us:.1f} | {cdr_us:.1f} | {rclpy_us / cdr_us:.2f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
