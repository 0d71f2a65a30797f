# Overlay of config/paper.yaml: the point-to-point task of "The best path" (fjr_dlcc.optimize).
# From rest at the paper path's start point (1.05, 1.05) m to rest at its end point (0.55, 1.30) m
# (config/paper.yaml's path at t = 0 and t = 5 s, elbow positive, by fjr_sim.kinematics.inverse;
# test/test_optimize.py checks these angles against it to 1e-15 rad), in 8 s; fjr picks the path.
#   python -m fjr_dlcc.optimize --config config/paper.yaml --config config/paper_task.yaml \
#       --out results/optimal
/**:
  ros__parameters:
    task:
      q_start: [0.051340167835932315, 1.468115991123032]   # joint angles at rest at t = 0 [rad]
      q_end: [0.3832825019689152, 1.5745463355840146]      # joint angles at rest at t = T [rad]
      duration: 8.0                                         # T [s]
    study:
      name: paper_task
