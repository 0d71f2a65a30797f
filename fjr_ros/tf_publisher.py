"""TfPublisher: an arm's frame poses at given link angles, published on /tf (tf2_msgs)."""

try:
    from tf2_msgs.msg import TFMessage
except ImportError as error:  # the ROS wheels have no tf2_msgs: run.sh builds it into the venv
    raise ImportError(f'{error}: tf2_msgs is built into the venv by run.sh; run `bash run.sh '
                      'test` once, or `<venv>/bin/python tools/build_tf2_msgs.py`') from error

from fjr_ros.cdr import encode_tf_message
from fjr_ros.qos import RELIABLE
from fjr_sim import poses
from fjr_sim import robot as robots
from fjr_sim.topics import TF_TOPIC


class TfPublisher:
    """Publishes fjr_sim.poses' frames (each actuated link, the tip) of a robot on /tf.

    One tf2_msgs/TFMessage per call: a TransformStamped per frame, all in the base link, as the
    recordings hold them (fjr_dlcc.tf), encoded by fjr_ros.cdr (a fraction of what rclpy's
    conversion costs: the emulated arm's thread publishes it).
    """

    def __init__(self, node, qos=RELIABLE):
        self._publisher = node.create_publisher(TFMessage, TF_TOPIC, qos)
        self._chain = None
        self._base, self._names = '', ()

    def use(self, robot):
        """Publish the frames of a config's `robot` (fjr_sim.params.Robot) from now on."""
        chain = robots.robot_chain(robot)
        if chain != self._chain:
            self._chain = chain
            self._base, self._names = poses.frames(chain)

    def publish(self, stamp_ns, q):
        """The frames at link angles q (n) [rad], stamped `stamp_ns` [ns].

        Returns the tip frame's position (x, y, z) [m] in the base link.
        """
        transforms = poses.transforms(self._names, poses.link_poses(self._chain, [q])[0])
        self._publisher.publish(encode_tf_message(stamp_ns, self._base, transforms))
        return transforms[-1][1]
