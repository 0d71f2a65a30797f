"""The markers RViz and Foxglove draw for a trial: the desired tip path, the true tip, the payload.

Plain data, no rclpy: the plant node builds visualization_msgs/msg/Marker messages from these
styles and fjr_ros.cdr encodes the same markers into the recordings. The path and the tip are
in the URDF's base link, posed at the origin with identity rotation (the path's points and the
tip's position carry the geometry); the payload's are in the tip frame (fixed to it, drawn
where /tf puts that frame), at its centre of mass with the frame's axes. All are ADD, with
lifetime 0 (kept until replaced).
"""

from dataclasses import dataclass, replace

from fjr_sim.payload import radii

# visualization_msgs/msg/Marker type and action constants
SPHERE = 2
LINE_STRIP = 4
ADD = 0


@dataclass(frozen=True)
class MarkerStyle:
    """What one marker is: namespace and id (RViz replaces a marker of the same pair), look."""

    ns: str
    id: int
    type: int  # a visualization_msgs/msg/Marker type: SPHERE, LINE_STRIP
    scale: tuple[float, float, float]  # [m]: SPHERE diameters; LINE_STRIP line width in x
    color: tuple[float, float, float, float]  # r, g, b, a in [0, 1]


# The desired tip path: every control sample of the path, once per trial.
DESIRED_PATH = MarkerStyle('fjr/desired_path', 0, LINE_STRIP, (0.01, 0.0, 0.0),
                           (0.2, 0.6, 1.0, 1.0))
# The true tip, moved every clock_steps control periods.
TIP = MarkerStyle('fjr/tip', 0, SPHERE, (0.05, 0.05, 0.05), (1.0, 0.4, 0.1, 1.0))
# The payload's centre of mass, in the tip frame: a sphere of fixed size.
PAYLOAD_COM = MarkerStyle('fjr/payload', 0, SPHERE, (0.03, 0.03, 0.03), (0.9, 0.1, 0.6, 1.0))
# The payload's ellipsoid of gyration, in the tip frame: diameters 2·r along its axes.
PAYLOAD_GYRATION = MarkerStyle('fjr/payload', 1, SPHERE, (0.0, 0.0, 0.0), (0.9, 0.1, 0.6, 0.3))


def payload_markers(robot):
    """[(style, position [m])] of robot's payload body in robot.tip_frame.

    Its centre of mass (robot.payload_com), and the ellipsoid of gyration there (diameters
    2·r_x, 2·r_y, 2·r_z along the tip frame's axes) when every radius is positive (a marker of
    zero size is not drawn).
    """
    com = tuple(robot.payload_com)
    out = [(PAYLOAD_COM, com)]
    r = radii(robot)
    if all(v > 0.0 for v in r):
        out.append((replace(PAYLOAD_GYRATION, scale=tuple(2.0 * v for v in r)), com))
    return out
