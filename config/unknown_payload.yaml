# Overlay of config/paper.yaml: the controller does not know the payload; its model carries none.
#   python -m fjr_dlcc.study --config config/paper.yaml --config config/unknown_payload.yaml \
#       --out results/unknown_payload
/**:
  ros__parameters:
    controller:
      model_knows_payload: false  # the model carries model_payload, whatever the arm holds
      model_payload: 0.0          # [kg]
    study:
      name: unknown_payload
