"""The state the law acts on when it looks ahead: `controller.predict_steps` (pure: no rclpy).

A controller whose measurement is d periods old (sensing.delay_steps), or whose command acts a
period after the state it answers (a real arm behind ros2_control), tracks the path late. With
predict_steps = p the law acts on x̂: the state it sees rolled forward p periods through its own
model (the controller's parameters pm, the motor band, RK4 as the plant: fjr_sim.plant_step)
under the last p commands it sent, oldest first; while fewer have been sent, under those. The
trial engine (fjr_controller.engine) fuses the same step expressions.
"""

from collections import deque

from fjr_sim.compiled import BufferedCall
from fjr_sim.plant_step import plant_step


class Predictor:
    """Rolls a seen state forward by the controller's model under the commands it sent."""

    def __init__(self, setup):
        c = setup.config
        self.steps = c.controller.predict_steps
        self._sent = deque(maxlen=self.steps)
        self._pm, self._motor, self._h = setup.pm, setup.motor, setup.period_ns / 1e9
        self._step = (BufferedCall(plant_step(setup.chain, c.robot.gravity, c.plant.substeps))
                      if self.steps else None)

    def ahead(self, seen):
        """x̂: `seen` (4n) after the commands sent, at most predict_steps of them."""
        x = seen
        for tau in self._sent:
            x = tuple(self._step(x, tau, self._pm, self._motor, self._h)[0].tolist())
        return x

    def sent(self, tau):
        """The command `tau` [N·m] was sent."""
        if self.steps:
            self._sent.append(tuple(tau))
