"""The coordinates of the tip frame that a cartesian path (path) or a task's end (task) gives.

Its origin in the base frame x, y, z [m], and its fixed-axis angles roll, pitch, yaw [rad]:
R = Rz(yaw)·Ry(pitch)·Rx(roll), as URDF's rpy.
"""

COORDINATES = ('x', 'y', 'z', 'roll', 'pitch', 'yaw')
ANGLES = ('roll', 'pitch', 'yaw')
