"""TimedSender (fjr_sim.timed_sender): messages out of a C thread at their due times, in order.

References: the monotonic clock (no message goes out before its due time), the bytes a
subscription of the same topic receives (each message as offered, in the order offered,
nothing after stop), and the queue's documented size (SLOTS).
"""

import time

import pytest

from fjr_sim import compiled
from fjr_sim.timed_sender import SLOTS, SenderError, TimedSender

PERIOD_NS = 2_000_000
TOPIC = '/fjr_test/timed'


@pytest.fixture
def topic(ros_probe):
    """(publisher, received messages) of a std_msgs/String topic the probe also listens to."""
    from std_msgs.msg import String

    _, received = ros_probe.collect(TOPIC, String)
    publisher = ros_probe.node.create_publisher(String, TOPIC, ros_probe.qos)
    assert ros_probe.spin_until(lambda: publisher.get_subscription_count() >= 1, 30)
    return publisher, received


def encoded(text):
    """A std_msgs/String as the CDR bytes rclpy would publish."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    return serialize_message(String(data=text))


def test_messages_go_out_at_their_due_times_in_the_order_offered(ros_probe, topic):
    """Never before its due time; each as offered; one offered late goes out at once."""
    publisher, received = topic
    sender = TimedSender(publisher.handle.pointer)
    try:
        start = time.monotonic_ns() + 20 * PERIOD_NS
        sent = []
        for k in range(100):
            assert sender.offer(start + k * PERIOD_NS, encoded(f'state {k}'))
            out = sender.wait_sent(10**9)
            assert out is not None and out.rc == 0 and out.due_ns == start + k * PERIOD_NS
            sent.append(out)
        late_due = time.monotonic_ns() - 10**9  # a second overdue
        offered = time.monotonic_ns()
        assert sender.offer(late_due, encoded('late'))
        late = sender.wait_sent(10**9)
    finally:
        sender.close()
    assert all(s.sent_ns >= s.due_ns for s in sent)
    assert late.due_ns == late_due and late.sent_ns >= offered
    assert ros_probe.spin_until(lambda: len(received) == 101, 30), len(received)
    assert [m.data for m in received] == [f'state {k}' for k in range(100)] + ['late']


def test_stop_drops_the_queued_messages_and_a_full_queue_refuses(ros_probe, topic):
    """After stop nothing goes out, even once due; stop and close do not wait for that time.

    The next message the same publisher sends after their due time arrives alone.
    """
    from std_msgs.msg import String

    publisher, received = topic
    sender = TimedSender(publisher.handle.pointer)
    try:
        due = time.monotonic_ns() + 10**9  # a second ahead
        assert all(sender.offer(due, encoded(f'queued {k}')) for k in range(SLOTS))
        assert not sender.offer(due, encoded('one too many'))
        sender.stop()
        assert sender.wait_sent(10**9) is None
    finally:
        sender.close()
    assert time.monotonic_ns() < due  # stopped and closed before it
    assert ros_probe.spin_until(lambda: time.monotonic_ns() > due + 200_000_000, 30)
    publisher.publish(String(data='after'))
    assert ros_probe.spin_until(lambda: received, 30)
    assert [m.data for m in received] == ['after']


def test_without_a_compiler_it_says_what_to_install(monkeypatch):
    monkeypatch.setattr(compiled, 'compiler', lambda: None)
    monkeypatch.setattr(TimedSender, '_lib', None)
    with pytest.raises(SenderError, match='apt-get install gcc'):
        TimedSender(0)
