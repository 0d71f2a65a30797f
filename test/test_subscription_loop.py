"""fjr_ros.loop.SubscriptionLoop: per-step subscriptions served on their own thread.

In this process, in the probe's private domain and rclpy context: a node with a loop is spun by
an ordinary executor (as `ros2 run` spins the nodes) while the probe publishes to it. Reference:
the messages published, in order; the thread names seen by the callbacks.
"""

import threading

from std_msgs.msg import Float64MultiArray

from fjr_ros.loop import SubscriptionLoop
from fjr_ros.qos import RELIABLE


def start_node_with_loop(probe, callback):
    """A node in the probe's context with `callback` on /loop_test, its loop started and spun."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    node = rclpy.create_node('loop_test', context=probe.context)
    loop = SubscriptionLoop(node)
    loop.subscribe(Float64MultiArray, '/loop_test', callback, RELIABLE)
    loop.start()
    executor = SingleThreadedExecutor(context=probe.context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    return node, loop, executor, spinner


def connected_publisher(probe):
    """A probe publisher on /loop_test, matched with the node's subscription."""
    publisher = probe.publisher('/loop_test', Float64MultiArray)
    assert probe.spin_until(lambda: publisher.get_subscription_count() == 1)
    return publisher


def publish_counting(probe, count):
    """Publish 0.0, 1.0, … (count values) on /loop_test once the node's subscription matched."""
    publisher = connected_publisher(probe)
    for k in range(count):
        publisher.publish(Float64MultiArray(data=[float(k)]))


def stop_node(node, loop, executor, spinner):
    """Stop spinning, stop the loop, destroy the node (the order the fjr nodes use)."""
    executor.shutdown()
    spinner.join(5.0)
    loop.stop()
    node.destroy_node()


def test_messages_reach_the_callback_in_order_on_the_loop_thread_only(ros_probe):
    """Every message once, in publishing order, and never from the executor's thread."""
    seen, threads = [], set()

    def on_message(msg):
        seen.append(msg.data[0])
        threads.add(threading.current_thread().name)

    parts = start_node_with_loop(ros_probe, on_message)
    try:
        publish_counting(ros_probe, 200)
        assert ros_probe.spin_until(lambda: len(seen) >= 200)
        ros_probe.spin_for(0.2)
    finally:
        stop_node(*parts)
    assert seen == [float(k) for k in range(200)]
    assert threads == {'loop_test-subscriptions'}


def test_a_failing_callback_is_logged_and_the_loop_keeps_serving(ros_probe, capfd):
    """A callback that raises: the error and its traceback are logged, later messages served."""
    seen = []

    def on_message(msg):
        if msg.data[0] == 1.0:
            raise ValueError('bad message')
        seen.append(msg.data[0])

    parts = start_node_with_loop(ros_probe, on_message)
    try:
        publish_counting(ros_probe, 3)
        assert ros_probe.spin_until(lambda: len(seen) >= 2)
    finally:
        stop_node(*parts)
    assert seen == [0.0, 2.0]
    err = capfd.readouterr().err
    assert '/loop_test callback failed' in err and 'ValueError: bad message' in err


def test_the_loop_holds_its_lock_while_a_callback_runs(ros_probe):
    """A callback runs under `lock`: while another thread holds it, no message is handled."""
    seen = []
    parts = start_node_with_loop(ros_probe, lambda msg: seen.append(msg.data[0]))
    loop = parts[1]
    try:
        publisher = connected_publisher(ros_probe)
        with loop.lock:
            publisher.publish(Float64MultiArray(data=[1.0]))
            ros_probe.spin_for(0.3)
            assert seen == []
        assert ros_probe.spin_until(lambda: seen == [1.0])
    finally:
        stop_node(*parts)


def test_stop_ends_the_thread(ros_probe):
    """stop() returns once the loop's thread has ended."""
    node, loop, executor, spinner = start_node_with_loop(ros_probe, lambda msg: None)
    names = {t.name for t in threading.enumerate()}
    assert 'loop_test-subscriptions' in names
    stop_node(node, loop, executor, spinner)
    assert 'loop_test-subscriptions' not in {t.name for t in threading.enumerate()}
