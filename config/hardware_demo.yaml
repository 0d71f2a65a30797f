# Overlay of config/paper.yaml + config/paper_rest_to_rest.yaml for `bash run.sh hardware-demo`:
# the emulated arm and the controller at 500 Hz. Both are Python processes on the machine that
# also records the run; on this 2-core machine at 1 kHz 7 to 14 % of the states were answered
# after the next one was due, which the supervisor refuses to judge (README, "On a real arm").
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
