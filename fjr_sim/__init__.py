"""fjr_sim: the two-link flexible-joint arm (model, motors, path, integrator); no ROS here."""

__version__ = '0.1.0'
