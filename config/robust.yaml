# Overlay of config/paper.yaml: the robust study. The controller does not know the payload, the
# true plant's K and Jr are off by up to ±10 %, and the controller sees a 20-bit encoder's angles
# with noise, one control period late. 32 drawn true plants and noise streams per method.
#   python -m fjr_dlcc.study --config config/paper.yaml --config config/robust.yaml \
#       --out results/robust
/**:
  ros__parameters:
    controller:
      model_knows_payload: false  # the model carries model_payload, whatever the arm holds
      model_payload: 0.0          # [kg]
    sensing:
      delay_steps: 1              # the controller acts on the state of one period before
      position_noise: 2.0e-6      # angle noise, links and rotors [rad]
      velocity_noise: 2.0e-5      # speed noise [rad/s]
      encoder_resolution: 5.99e-6  # 2π/2²⁰: a 20-bit encoder [rad]
      seed: 0                     # the nominal trials' noise (each draw has its own)
    robust:
      draws: 32                   # drawn true plants and noise streams
      seed: 0                     # seed of the draws
      K: 0.1                      # true K uniform in (1 ± 0.1)·robot.K
      Jr: 0.1                     # true Jr uniform in (1 ± 0.1)·robot.Jr
    study:
      name: robust
