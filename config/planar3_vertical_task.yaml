# Overlay of config/planar3_vertical.yaml: its joint path's end points as a rest-to-rest task
# (gravity −y: the rest states hold the springs' static deflection against gravity, which grows
# with the payload), in the path's 5 s; fjr picks the path.
#   python -m fjr_dlcc.optimize --config config/planar3_vertical.yaml \
#       --config config/planar3_vertical_task.yaml --out results/optimal_planar3
/**:
  ros__parameters:
    task:
      q_start: [-1.2, 0.8, 0.5]    # the path at t = 0 [rad]
      q_end: [-0.4, 1.2, -0.3]     # the path at t = 5 s [rad]
      duration: 5.0                # T [s]
    study:
      name: planar3_vertical_task
