# Overlay of config/paper.yaml + config/paper_rest_to_rest.yaml for `bash run.sh hardware-demo`:
# the emulated arm and the controller at 500 Hz. Both share the machine with the supervisor,
# which records the run; at 1 kHz one run on this 2-core machine left 0.44 % of the states
# unanswered within their period (judged), and 500 Hz leaves room on a slower machine (README,
# "On a real arm").
#   bash run.sh hardware-demo        # or, by hand:
#   python -m fjr_dlcc.launch_hardware --config config/paper.yaml \
#       --config config/paper_rest_to_rest.yaml --config config/hardware_demo.yaml \
#       --emulated --rest-pose 0.10,1.42 --search
/**:
  ros__parameters:
    controller:
      rate_hz: 500.0
    study:
      name: hardware_demo
