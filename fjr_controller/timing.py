"""How a controller on the wall clock keeps up: latency and gaps of its states (pure: no rclpy).

For every state it answers, the controller notes the state's stamp (the driver's clock), when
it received it and when its command went out (this machine's wall clock). On one machine the
driver's clock is this one, so `published − stamp` is the state → command latency the arm sees,
the part of the period the command is late by. It splits into `received − stamp` (arrival: the
driver's publishing and the transport, up to this node's thread) and `published − received`
(processing: this node), which across machines is what remains comparable. Where the
middleware says when the driver's publisher wrote the state and when this process's middleware
had it (rmw's message info: source and received timestamps), the arrival splits once more:
`written − stamp` (the driver sent it late), `delivered − written` (transport: the middleware
of both, up to its thread in this process) and `received − delivered` (handoff: from the
middleware's thread to this node's loop thread). Latencies are counted in histograms
(fjr_sim.histogram: constant memory, percentiles exact to a bin).

A state counts as unanswered within its period when its command went out more than one period
after its stamp (or it got none: `unanswered`); gaps between consecutive stamps of more than
1.5 periods are late states, a stamp seen again a duplicate.
"""

from fjr_sim.histogram import Histogram


class Timing:
    """The latency and gap figures of one run of a controller at `period_ns`."""

    def __init__(self, period_ns):
        self.period_ns = period_ns
        self.latency = Histogram()  # stamp → command out [ns]
        self.arrival = Histogram()  # stamp → received: the driver and the transport [ns]
        self.processing = Histogram()  # received → command out [ns]
        self.sent = Histogram()  # stamp → written by the driver's middleware [ns]
        self.transport = Histogram()  # written → delivered to this process's middleware [ns]
        self.handoff = Histogram()  # delivered → received by this node's thread [ns]
        self.states = self.answered = self.late = self.duplicated = 0
        self.not_within_period = 0
        self.first_stamp = self.last_stamp = None

    def state(self, stamp_ns):
        """A state stamped `stamp_ns` arrived: its gap to the last one."""
        self.states += 1
        if self.last_stamp is not None:
            gap = stamp_ns - self.last_stamp
            if gap <= 0:
                self.duplicated += 1
            elif gap > 1.5 * self.period_ns:
                self.late += 1
        else:
            self.first_stamp = stamp_ns
        self.last_stamp = stamp_ns if self.last_stamp is None else max(self.last_stamp, stamp_ns)

    def answered_state(self, stamp_ns, received_ns, published_ns, written_ns=0, delivered_ns=0):
        """The command answering the state `stamp_ns` went out at `published_ns`.

        `written_ns`, `delivered_ns`: the middleware's source and received timestamps of the
        state [ns], 0 where it gives none (then the arrival is not split).
        """
        if written_ns and delivered_ns:
            self.sent.add(written_ns - stamp_ns)
            self.transport.add(delivered_ns - written_ns)
            self.handoff.add(received_ns - delivered_ns)
        self.answered += 1
        self.latency.add(published_ns - stamp_ns)
        self.arrival.add(received_ns - stamp_ns)
        self.processing.add(published_ns - received_ns)
        if published_ns - stamp_ns > self.period_ns:
            self.not_within_period += 1

    def summary(self):
        """The figures as plain values (milliseconds, counts, shares)."""
        span = (self.last_stamp - self.first_stamp) if self.states > 1 else 0
        unanswered = self.states - self.answered + self.not_within_period
        return {
            'states': self.states, 'answered': self.answered,
            'rate_hz': (self.states - 1) / span * 1e9 if span > 0 else 0.0,
            'latency_p50_ms': self.latency.percentile(50) / 1e6,
            'latency_p99_ms': self.latency.percentile(99) / 1e6,
            'latency_max_ms': self.latency.largest / 1e6,
            'arrival_p50_ms': self.arrival.percentile(50) / 1e6,
            'arrival_p99_ms': self.arrival.percentile(99) / 1e6,
            'processing_p50_ms': self.processing.percentile(50) / 1e6,
            'processing_p99_ms': self.processing.percentile(99) / 1e6,
            **{f'{name}_p{q}_ms': getattr(self, name).percentile(q) / 1e6
               for name in ('sent', 'transport', 'handoff') for q in (50, 99)},
            'unanswered_within_period': unanswered,
            'unanswered_share': unanswered / self.states if self.states else 0.0,
            'late_states': self.late, 'duplicated_states': self.duplicated,
        }
