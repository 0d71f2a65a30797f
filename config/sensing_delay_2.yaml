# Overlay of config/paper.yaml: the measurement reaches the controller 2 period(s) late.
#   python -m fjr_dlcc.study --config config/paper.yaml --config config/sensing_delay_2.yaml \
#       --out results/delay_2 [--predict-steps 2]
/**:
  ros__parameters:
    sensing:
      delay_steps: 2
    study:
      name: delay_2
