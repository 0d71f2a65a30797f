"""The topic names of fjr's ROS contract (README, "Topics, services, parameters"); no rclpy."""

STATE_TOPIC = '/joint_states'  # what the sensors give the controller (sensing applied)
TRUE_STATE_TOPIC = '/fjr/true_joint_states'  # the simulated arm's true state (no sensing)
COMMAND_TOPIC = '/effort_controller/commands'
CLOCK_TOPIC = '/clock'
DIAGNOSTICS_TOPIC = '/diagnostics'
ROBOT_DESCRIPTION_TOPIC = '/robot_description'  # the URDF text (transient local)
TF_TOPIC = '/tf'  # link poses (tf2_msgs/TFMessage, fjr_sim.poses): live and in the bags
# visualization_msgs/MarkerArray (fjr_sim.markers), a topic each: a latched one keeps only its
# last message, which would be a tip marker if they shared a topic.
PATH_MARKERS_TOPIC = '/fjr/markers/desired_path'  # the desired tip path, per trial, latched
TIP_MARKERS_TOPIC = '/fjr/markers/tip'  # the true tip, every clock_steps control periods
PAYLOAD_MARKERS_TOPIC = '/fjr/markers/payload'  # the payload body in the tip frame, latched
