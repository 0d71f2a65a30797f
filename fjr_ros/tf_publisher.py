"""TfPublisher: an arm's frame poses at given link angles, published on /tf (tf2_msgs)."""

from geometry_msgs.msg import TransformStamped

try:
    from tf2_msgs.msg import TFMessage
except ImportError as error:  # the ROS wheels have no tf2_msgs: run.sh builds it into the venv
    raise ImportError(f'{error}: tf2_msgs is built into the venv by run.sh; run `bash run.sh '
                      'test` once, or `<venv>/bin/python tools/build_tf2_msgs.py`') from error

from fjr_ros.qos import RELIABLE
from fjr_sim import poses
from fjr_sim import robot as robots
from fjr_sim.topics import TF_TOPIC


class TfPublisher:
    """Publishes fjr_sim.poses' frames (each actuated link, the tip) of a robot on /tf.

    One tf2_msgs/TFMessage per call: a TransformStamped per frame, all in the base link, as the
    recordings hold them (fjr_dlcc.tf). The message is built once per robot and refilled.
    """

    def __init__(self, node, qos=RELIABLE):
        self._publisher = node.create_publisher(TFMessage, TF_TOPIC, qos)
        self._chain = None
        self._names = ()
        self._message = TFMessage()

    def use(self, robot):
        """Publish the frames of a config's `robot` (fjr_sim.params.Robot) from now on."""
        chain = robots.robot_chain(robot)
        if chain == self._chain:
            return
        base, self._names = poses.frames(chain)
        self._chain = chain
        transforms = []
        for name in self._names:
            t = TransformStamped(child_frame_id=name)
            t.header.frame_id = base
            transforms.append(t)
        self._message = TFMessage(transforms=transforms)

    def publish(self, stamp, q):
        """The frames at link angles q (n) [rad], stamped `stamp` (builtin_interfaces/Time)."""
        frame_poses = poses.link_poses(self._chain, [q])[0]
        for t, (_, xyz, quaternion) in zip(self._message.transforms,
                                           poses.transforms(self._names, frame_poses)):
            t.header.stamp = stamp
            p, r = t.transform.translation, t.transform.rotation
            p.x, p.y, p.z = xyz
            r.x, r.y, r.z, r.w = quaternion
        self._publisher.publish(self._message)
