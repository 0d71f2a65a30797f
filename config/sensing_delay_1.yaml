# Overlay of config/paper.yaml: the measurement reaches the controller 1 period(s) late.
#   python -m fjr_dlcc.study --config config/paper.yaml --config config/sensing_delay_1.yaml \
#       --out results/delay_1 [--predict-steps 1]
/**:
  ros__parameters:
    sensing:
      delay_steps: 1
    study:
      name: delay_1
