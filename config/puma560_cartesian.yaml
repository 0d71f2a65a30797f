# The PUMA 560 of config/puma560.yaml on a Cartesian task with orientation: tool0 moves along a
# straight line and turns about all three axes (minimum-jerk profiles); six coordinates for six
# joints, by numerical inverse kinematics (fjr_sim.ik) from the branch of seed_q (elbow up,
# wrist flipped so that the tool points down).
#   python -m fjr_dlcc.study --config config/puma560_cartesian.yaml --out results/puma560_cartesian
/**:
  ros__parameters:
    use_sim_time: true
    robot:
      urdf: puma560.urdf
      tip_frame: tool0
      gravity: [0.0, 0.0, -9.81]
      Jr: [0.784, 2.325, 0.577, 0.191, 0.171, 0.194]  # Jm·G² [kg·m²]
      K: [2000.0, 2000.0, 1000.0, 50.0, 50.0, 50.0]  # [N·m/rad]
    motor:
      tau_stall: [100.0, 60.0, 40.0, 10.0, 10.0, 10.0]  # link side [N·m]
      w_noload: 10.0          # link side, each joint [rad/s]
    path:
      # The tool pose, all six coordinates of tool0 in the base frame: from its pose at seed_q
      # 0.1 m along x, 0.3 m along y and 0.2 m up while roll −0.3, pitch +0.3, yaw −0.5 rad;
      # each x0 + Δ·(10τ³ − 15τ⁴ + 6τ⁵), τ = t/T, in ascending powers of t.
      type: cartesian
      duration: 5.0           # T [s]
      x: [0.596303, 0.0, 0.0, 0.008, -0.0024, 0.000192]      # [m]
      y: [-0.15005, 0.0, 0.0, 0.024, -0.0072, 0.000576]      # [m]
      z: [-0.114354, 0.0, 0.0, 0.016, -0.0048, 0.000384]     # [m]
      roll: [3.141593, 0.0, 0.0, -0.024, 0.0072, -0.000576]  # about base x [rad]: tool down
      pitch: [0.0, 0.0, 0.0, 0.024, -0.0072, 0.000576]       # about base y [rad]
      yaw: [3.141593, 0.0, 0.0, -0.04, 0.012, -0.00096]      # about base z [rad]
      seed_q: [0.0, 0.785398163397, 3.14159265359, 0.0, -0.785398163397, 0.0]  # [rad]
      singularity_margin: 0.05
    controller:
      method: link_fl
      poles: [-40.0]          # [1/s]: link_fl tracks the tip to 0.27 µm (−10: 79 µm, the ZOH)
      rate_hz: 1000.0
      initial_state: design
      model_knows_payload: true
      model_payload: 0.0
    study:
      name: puma560_cartesian
      methods: [link_fl, rotor_fl, joint_fl, feedforward]
      r_p: 0.0079
      tolerance: 0.005
      payload_step: 0.25
      max_payload: 20.0
      probe_steps: 2
      m_ref: 1.0
