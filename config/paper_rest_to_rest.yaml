# Overlay of config/paper.yaml: the paper's arm from its path's start point to its end point,
# rest to rest in 8 s along the 9th-order polynomial of each joint whose first four derivatives
# vanish at both ends: q(t) = q0 + (q1 - q0)·(126 s⁵ − 420 s⁶ + 540 s⁷ − 315 s⁸ + 70 s⁹),
# s = t/T (coefficient k below: (q1 − q0)·a_k/T^k). q0, q1: the paper path at t = 0 and 5 s
# (its analytic inverse kinematics, elbow up). A task a real arm can start and end at rest:
# the hardware flow (docs/hardware.md) runs it.
#   python -m fjr_dlcc.study --config config/paper.yaml --config config/paper_rest_to_rest.yaml \
#       --out results/rest_to_rest
/**:
  ros__parameters:
    path:
      type: joint
      duration: 8.0
      q:
        joint1: [0.051340167835932315, 0.0, 0.0, 0.0, 0.0, 0.0012763895904771682,
                 -0.0005318289960321534, 8.547251721945323e-05, -6.232371047251798e-06,
                 1.731214179792166e-07]
        joint2: [1.468115991123032, 0.0, 0.0, 0.0, 0.0, 0.00040924754034679607,
                 -0.0001705198084778317, 2.7404969219651525e-05, -1.9982790055995904e-06,
                 5.550775015554417e-08]
    study:
      name: rest_to_rest
