"""fjr_dlcc: DLCC constraints, search, study and recordings; no ROS outside node.py."""
