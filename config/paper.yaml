# fjr's default robot, path, controller and study (docs/design.md §1), chosen to reproduce the paper's
# case study. One ROS 2 parameters file drives every node and the pure tools:
#   ros2 run fjr plant --ros-args --params-file config/paper.yaml
#   python -m fjr_dlcc.study --config config/paper.yaml --out results/paper
# SI units, radians.
/**:
  ros__parameters:
    use_sim_time: true
    robot:
      l1: 1.0             # link 1 length [m]
      l2: 1.0             # link 2 length [m]
      m1: 1.0             # link 1 mass [kg]
      m2: 1.0             # link 2 mass [kg]
      lc1: 0.5            # joint 1 to link 1 centre of mass [m]
      lc2: 0.5            # joint 2 to link 2 centre of mass [m]
      I1: 0.0833333333333333  # link 1 inertia about its centre of mass, 1/12 [kg·m²]
      I2: 0.0833333333333333  # link 2 inertia about its centre of mass, 1/12 [kg·m²]
      m_ee: 0.0           # end-effector mass at the tip, without payload [kg]
      Jr: 3.0             # rotor inertia reflected to the link side [kg·m²]
      K: 20.0             # joint stiffness [N·m/rad]
    motor:
      tau_stall: 0.424    # stall torque [N·m]
      w_noload: 1.0       # no-load speed [rad/s]
    path:
      x: [1.05, 0.0, -0.02]   # x_d(t) = 1.05 − 0.02·t², ascending powers of t [m]
      y: [1.05, 0.0, 0.01]    # y_d(t) = 1.05 + 0.01·t² [m]
      duration: 5.0           # T [s]
      elbow: positive         # q2 > 0 along the path
      singularity_margin: 0.05  # smallest |sin q2| allowed along the path [-]
    controller:
      method: link_fl         # link_fl | rotor_fl | joint_fl | feedforward
      poles: [-10.0]          # closed-loop poles [1/s]; one value: every pole there
      rate_hz: 1000.0         # control rate [Hz], zero-order hold
      initial_state: design   # design | rest (unloaded springs)
      model_knows_payload: true  # the controller's model carries the true payload
      model_payload: 0.0      # payload in the controller's model when it does not [kg]
    plant:
      substeps: 1             # RK4 steps per control period
      runaway_angle: 100.0    # |angle| that ends a trial as diverged [rad]
      runaway_speed: 1000.0   # |angular speed| that ends a trial as diverged [rad/s]
    study:
      name: paper             # recordings go to bags/<name>/
      methods: [link_fl, rotor_fl, joint_fl, feedforward]
      r_p: 0.0079             # allowed tip deviation R_p [m]
      tolerance: 0.005        # bisection tolerance on the payload [kg]
      payload_step: 0.25      # payload increment before the first failure [kg]
      max_payload: 20.0       # the search stops here [kg]
      probe_steps: 2          # steps tried above the first failure (non-monotonicity check)
      m_ref: 1.0              # reference mass of the coefficient method [kg]
