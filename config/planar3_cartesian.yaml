# The arm of config/planar3_vertical.yaml (3 joints in a vertical plane, gravity along −y) on a
# Cartesian task with orientation: its tip frame moves along a straight line while it turns, a
# minimum-jerk profile; the joints come from numerical inverse kinematics (fjr_sim.ik), three
# joints for the three coordinates x, y, yaw (z, roll and pitch the planar arm cannot change).
#   python -m fjr_dlcc.study --config config/planar3_cartesian.yaml --out results/planar3_cartesian
/**:
  ros__parameters:
    use_sim_time: true
    robot:
      urdf: planar3_vertical.urdf
      tip_frame: tip
      gravity: [0.0, -9.81, 0.0]  # the x–y plane is vertical [m/s²]
      Jr: [5.0, 3.0, 1.0]     # rotor inertia reflected to the link side [kg·m²]
      K: [30.0, 20.0, 10.0]   # joint stiffness [N·m/rad]
    motor:
      tau_stall: 60.0         # stall torque, each joint [N·m]
      w_noload: 5.0           # no-load speed, each joint [rad/s]
    path:
      # The tool pose: x, y (the tip's origin) and yaw (its angle in the plane), a straight line
      # from (0.85, -0.59) m to (1.0, 0.24) m while yaw goes 0.1 -> 0.5 rad; each
      # x0 + Δ·(10τ³ − 15τ⁴ + 6τ⁵), τ = t/T, in ascending powers of t.
      type: cartesian
      duration: 5.0           # T [s]
      x: [0.85, 0.0, 0.0, 0.012, -0.0036, 0.000288]        # [m]
      y: [-0.59, 0.0, 0.0, 0.0664, -0.01992, 0.0015936]    # [m]
      yaw: [0.1, 0.0, 0.0, 0.032, -0.0096, 0.000768]       # [rad]
      seed_q: [-1.2, 0.8, 0.5]  # near the start, elbows as in planar3_vertical.yaml [rad]
      singularity_margin: 0.05
    controller:
      method: link_fl
      poles: [-30.0]          # closed-loop poles [1/s]: link_fl tracks the tip to 0.083 µm
      rate_hz: 1000.0
      initial_state: design
      model_knows_payload: true
      model_payload: 0.0
    study:
      name: planar3_cartesian
      methods: [link_fl, rotor_fl, joint_fl, feedforward]
      r_p: 0.0079
      tolerance: 0.005
      payload_step: 0.25
      max_payload: 20.0
      probe_steps: 2
      m_ref: 1.0
