"""A run on a real arm: approach the path, follow it, stop, hold — one joint reference (pure).

A real arm stands still somewhere when a run begins and must come to rest after it; the paper's
path starts with a non-zero acceleration and ends at full speed. The plan joins, in plan time
τ (0 at the first state the controller answers):

    approach  [0, Ta]            q from rest at q_start to the path's jet at t = 0
    path      [Ta, Ta + T]       the configured path, t = τ − Ta
    stop      [Ta + T, Ta+T+Ts]  from the path's jet at t = T to rest at q_stop
    hold      beyond             q_stop at rest

Approach and stop are polynomials of degree 9 per joint that match the link angle and its first
four derivatives at both ends (link_fl's relative degree: its reference input needs q⁗), so the
reference is C⁴ where the segments meet and the springs' deflection, θ = q + s/K with the
flexible inverse dynamics s = M·q̈ + c + g, follows it smoothly. q_stop = q(T) + q̇(T)·Ts/2, the
point a constant deceleration would stop at. Ta and Ts are the shortest multiples of STEP_S that
keep the motor utilization (eq. 9 at the reference rotor speed θ̇ = q̇ + ṡ/K, torque
τ = Jr·θ̈ + s, with the declared payload) at SAMPLES points along them at most MARGIN, or at
most what the path itself asks where they join it, if that is more; if no segment keeps to that
(a path that ends accelerating asks more for a while after its end), within the band itself.
"""

import math

import numpy as np

from fjr_sim import robot as robots
from fjr_sim.arm import param_layout
from fjr_sim.motor_band import band
from fjr_sim.path import JointReference, PathError
from fjr_sim.reference import path_reference
from fjr_sim.state import link_angles, link_speeds

DEGREE = 9  # matches q, q̇, q̈, q⃛, q⁗ at both ends
ORDER = 4
STEP_S = 0.25  # approach and stop durations are multiples of this [s]
LONGEST_S = 60.0  # a longer approach or stop is refused (the motors cannot do it slower) [s]
MARGIN = 0.8  # largest motor utilization allowed along the approach and the stop [-]
SAMPLES = 401  # points along a segment where the utilization is checked
STOP_FACTOR = 4.0  # a hold's stop takes this many times the stall torques' stopping time


def _jet_polynomials(start, end, duration):
    """Coefficients (n × 10, ascending powers of s ∈ [0, duration]) matching two 5 × n jets."""
    powers = np.arange(DEGREE + 1)
    rows = []
    for s in (0.0, duration):
        for k in range(ORDER + 1):
            factor = np.array([math.perm(p, k) if p >= k else 0 for p in powers], dtype=float)
            with np.errstate(invalid='ignore'):
                rows.append(factor * np.where(powers >= k, s ** np.maximum(powers - k, 0), 0.0))
    A = np.array(rows)
    b = np.vstack([np.asarray(start, dtype=float), np.asarray(end, dtype=float)])  # (10, n)
    return np.linalg.solve(A, b).T


def _derivative_rows(coefficients):
    """(5n × 10): row k·n + i holds d^k q_i/ds^k's coefficients of s⁰ … s⁹."""
    n = coefficients.shape[0]
    rows, c = [], coefficients
    for k in range(ORDER + 1):
        rows.append(np.hstack([c, np.zeros((n, k))]))
        c = c[:, 1:] * np.arange(1, c.shape[1])
    return np.vstack(rows)


class Segment:
    """A degree-9 jet polynomial from `start` to `end` (5 × n jets) over `duration` [s]."""

    def __init__(self, start, end, duration):
        self.start, self.end, self.duration = np.asarray(start), np.asarray(end), duration
        self._rows = _derivative_rows(_jet_polynomials(start, end, duration))
        self._powers = np.arange(DEGREE + 1)

    def jet(self, s):
        """The 5 × n jet at s ∈ [0, duration] [s]."""
        return (self._rows @ s ** self._powers).reshape(ORDER + 1, -1)

    def jets(self, times):
        """The jets (k × 5 × n) at the times (k) [s]."""
        values = self._rows @ np.asarray(times, dtype=float)[None, :] ** self._powers[:, None]
        return values.T.reshape(len(times), ORDER + 1, -1)


def utilization(robot, motor, payload, jets):
    """Largest motor utilization [-] along jets (k × 5 × n) of the link angles, with `payload`.

    Eq. 9 at the reference rotor speed, for the torque the flexible inverse dynamics asks.
    """
    p = robots.parameters(robot, payload)
    n = jets.shape[2]
    layout = param_layout(n)
    K, Jr = p[layout['K']], p[layout['Jr']]
    s, ds, dds = robots.numeric(robot).inverse_dynamics_jets(jets, p)
    tau = Jr * (jets[:, 2] + dds / K) + s
    lo, hi = band(robots.motor_vector(motor, n), jets[:, 1] + ds / K)
    limit = np.where(tau >= 0.0, hi, -lo)
    with np.errstate(divide='ignore'):
        return float(np.max(np.where(limit > 0.0, np.abs(tau) / limit, np.inf)))


def _utilization_along(segment, robot, motor, payload):
    """The largest motor utilization along `segment`, at SAMPLES points."""
    return utilization(robot, motor, payload,
                       segment.jets(np.linspace(0.0, segment.duration, SAMPLES)))


def _shortest(make, robot, motor, payload, bound, what, best_effort=False):
    """The Segment `make(duration)` of the fewest STEP_S within `bound`.

    Doubling, then bisection over multiples of STEP_S (a slower segment needs less torque).
    If none of at most LONGEST_S keeps to `bound` < 1, the band itself (1); if none keeps to
    that either: PathError, or with `best_effort` the least utilized of those tried.
    """
    tried = []
    steps = 1
    while True:
        segment = make(steps * STEP_S)
        tried.append((_utilization_along(segment, robot, motor, payload), segment))
        if tried[-1][0] <= bound:
            break
        steps *= 2
        if steps * STEP_S > LONGEST_S:
            if bound < 1.0:  # the path's own torque rises beyond its end: up to the band
                return _shortest(make, robot, motor, payload, 1.0, what, best_effort)
            if best_effort:
                return min(tried, key=lambda entry: entry[0])[1]
            raise PathError(f'no {what} of at most {LONGEST_S:g} s keeps the motors within '
                            f'their band (payload {payload:g} kg)')
    lo, hi = steps // 2, steps  # make(lo·STEP_S) does not fit (or lo = 0), make(hi·STEP_S) does
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if _utilization_along(make(mid * STEP_S), robot, motor, payload) <= bound:
            hi = mid
        else:
            lo = mid
    return make(hi * STEP_S)


class Plan:
    """Approach, path, stop and hold of `config` from rest at `q_start` [rad], with `payload`.

    `durations` (Ta, Ts) [s] gives the approach and stop as they were found before (a
    supervisor finds them once; the controller rebuilds the same plan at once); None: found.
    """

    def __init__(self, config, payload, q_start, durations=None):
        n = len(q_start)
        period_ns = config.controller.period_ns
        self.path = path_reference(config.path, config.robot, period_ns)
        self.T = config.path.duration
        rest = np.zeros((ORDER, n))
        begin = np.array(self.path.column(0.0)).reshape(ORDER + 1, n)
        finish = np.array(self.path.R[:, -1]).reshape(ORDER + 1, n)
        start = np.vstack([np.asarray(q_start, dtype=float), rest])
        arm = (config.robot, config.motor, payload)
        # The segments end where the path's own torque is: no bound below what it asks there.
        ends = utilization(*arm, np.array([begin, finish]))

        def approach(duration):
            return Segment(start, begin, duration)

        def stop(duration):
            q_stop = finish[0] + finish[1] * duration / 2.0
            return Segment(finish, np.vstack([q_stop, rest]), duration)

        if durations is not None:
            self.approach, self.stop = approach(durations[0]), stop(durations[1])
        else:
            self.approach = _shortest(approach, *arm, max(MARGIN, ends), 'approach')
            self.stop = _shortest(stop, *arm, max(MARGIN, ends), 'stop')
        self.Ta, self.Ts = self.approach.duration, self.stop.duration
        self._hold = np.concatenate([self.stop.end[0], np.zeros(ORDER * n)])

    @property
    def duration(self):
        """Approach, path and stop [s]."""
        return self.Ta + self.T + self.Ts

    @property
    def window(self):
        """(start, end) of the path in plan time [s]."""
        return self.Ta, self.Ta + self.T

    def column(self, tau):
        """The 5n jet [q_d, q̇_d, q̈_d, q⃛_d, q⁗_d] at plan time τ [s]."""
        if tau < self.Ta:
            return self.approach.jet(max(tau, 0.0)).reshape(-1)
        if tau <= self.Ta + self.T:
            return np.asarray(self.path.column(tau - self.Ta))
        if tau < self.duration:
            return self.stop.jet(tau - self.Ta - self.T).reshape(-1)
        return self._hold

    def reference(self, tau):
        """The JointReference at plan time τ [s]."""
        jet = self.column(tau).reshape(ORDER + 1, -1)
        return JointReference(*(tuple(row.tolist()) for row in jet))


class Stop:
    """From the arm's state `x` to rest, then hold: what the hold mode follows where it starts.

    The segment starts from the measured link angles and speeds, with the acceleration and jerk
    the springs give them through the model with `payload` (q⁗ taken as 0), and ends at rest at
    q + q̇·Ts/2. It is found at the first state of a hold, inside the control loop, so Ts is not
    searched for (Plan's segments are): STOP_FACTOR times the time the motors' stall torques
    take to stop the rotor and link inertias (Jr + M_ii)·|q̇_i|/τs_i at the speed they have, at
    least STEP_S; the controller clamps to the band. An arm at rest stays where it is; one
    stopped mid-run (an abort) comes to rest smoothly.
    """

    def __init__(self, config, payload, x):
        x = np.asarray(x, dtype=float)
        n = len(x) // 4
        p = robots.parameters(config.robot, payload)
        numeric = robots.numeric(config.robot)
        ddq, d3q = numeric.link_motion(x, p)
        q, dq = link_angles(x), link_speeds(x)
        start = np.vstack([q, dq, ddq, d3q, np.zeros(n)])
        inertia = p[param_layout(n)['Jr']] + np.diag(numeric.mass_matrix(q, p))
        stall = robots.motor_vector(config.motor, n)[:n]
        stopping = float(np.max(inertia * np.abs(dq) / stall))
        duration = max(STEP_S, STEP_S * math.ceil(STOP_FACTOR * stopping / STEP_S))
        end = np.vstack([q + dq * duration / 2.0, np.zeros((ORDER, n))])
        self.segment = Segment(start, end, duration)
        self._hold = np.concatenate([self.segment.end[0], np.zeros(ORDER * n)])

    def column(self, tau):
        """The 5n jet at τ [s] after the first state: the segment, then rest."""
        if tau < self.segment.duration:
            return self.segment.jet(max(tau, 0.0)).reshape(-1)
        return self._hold


class Hold:
    """Rest at `q` [rad]: the reference of the hold mode (approach and stop done, or aborted)."""

    def __init__(self, q):
        self._column = np.concatenate([np.asarray(q, dtype=float),
                                       np.zeros(ORDER * len(q))])

    def column(self, tau):
        """The 5n jet: q at rest, whatever the time."""
        return self._column
