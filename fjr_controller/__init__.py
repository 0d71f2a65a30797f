"""fjr_controller: the paper's control laws and the trial that runs one along the path; no ROS."""
