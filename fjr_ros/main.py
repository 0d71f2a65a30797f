"""The standard main of an fjr node, and where DDS discovery may reach (this host only)."""

import os
import signal
import sys

import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from fjr_sim.params import ConfigError
from fjr_sim.path import PathError

DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
SPIN_POLL_S = 0.25  # longest wait of a node's executor before it looks at its context [s]


def log_discovery_range(node):
    """Log the node's ROS_AUTOMATIC_DISCOVERY_RANGE (where its DDS discovery may reach)."""
    node.get_logger().info(f'{DISCOVERY_RANGE}={os.environ.get(DISCOVERY_RANGE, "")}')


def ensure_localhost_discovery():
    """Keep DDS on this host unless the user chose otherwise; call before rclpy.init."""
    os.environ.setdefault(DISCOVERY_RANGE, 'LOCALHOST')
    return os.environ[DISCOVERY_RANGE]


def run(node_class, args=None):
    """The standard main of an fjr node: init, spin until Ctrl-C or shutdown, clean up.

    On SIGINT and SIGTERM rclpy's own handler shuts the context down. Python's KeyboardInterrupt
    is not raised on top (it can land anywhere, e.g. in a __del__ that swallows it with a
    traceback). The executor waits at most SPIN_POLL_S at a time: rclpy's handler can shut the
    context down between two waits of rclpy.spin, whose next wait then never returns (seen
    here about once in 20 stops); and one that meets the context already shut down (rclpy
    raises RCLError then) ends as quietly.
    """
    ensure_localhost_discovery()
    signal.signal(signal.SIGINT, lambda signum, frame: None)  # rclpy chains to it after its own
    rclpy.init(args=args)
    node = None
    executor = SingleThreadedExecutor()
    code = 0
    try:
        node = node_class()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_POLL_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if rclpy.ok():
            raise
    except (ConfigError, PathError, InvalidParameterTypeException,
            InvalidParameterValueException) as error:
        rclpy.logging.get_logger(node_class.__name__).fatal(f'bad configuration: {error}')
        code = 2
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)
