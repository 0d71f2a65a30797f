"""The paper's four control laws with one interface: `law.torque(t, x) -> (tau1, tau2)` [N·m].

Each law holds the controller's own model (`ArmModel`, whose payload may differ from the true
one), a joint reference `reference(t) -> JointReference` and its gains (fjr_controller.gains).
"""

from fjr_controller.reference import CachedReference, rotor_reference, rotor_reference_table
from fjr_sim.state import State


def _fourth_order_v(gains, e, de, dde, d3e, d4q_d):
    """V = q_d⁗ − k3·e⃛ − k2·ë − k1·ė − k0·e (paper eq. 5 with r = 4)."""
    k0, k1, k2, k3 = gains
    return d4q_d - k3 * d3e - k2 * dde - k1 * de - k0 * e


class LinkFL:
    """Controller 1: link angles as outputs, relative degree 4, full-state linearization.

    q̈ = D⁻¹·(K·(th − q) − c), q⃛ = D⁻¹·(K·(θ̇ − q̇) − Ḋ·q̈ − ċ), then
    tau = Jr·K⁻¹·(D·v + c̈ + 2·Ḋ·q⃛ + D̈·q̈) + Jr·q̈ + K·(th − q) gives q⁗ = v (paper eq. 21).
    """

    def __init__(self, model, reference, gains):
        self.model, self.reference, self.gains = model, reference, tuple(gains)

    def torque(self, t, x):
        """Torque [N·m] at time t [s] and state x."""
        r = self.reference(t)
        m = self.model
        q1, q2, th1, th2, dq1, dq2, dth1, dth2 = x
        a = m.link_acceleration(q1, q2, th1, th2, dq1, dq2)
        q, dq = (q1, q2), (dq1, dq2)
        _, ds_without_jerk, _ = m.spring_torque_jet(q, dq, a, (0.0, 0.0), (0.0, 0.0))
        d11, d12, d22 = m.mass_matrix(q2)
        det = d11 * d22 - d12 * d12
        K = m.K
        b1 = K * (dth1 - dq1) - ds_without_jerk[0]
        b2 = K * (dth2 - dq2) - ds_without_jerk[1]
        j = ((d22 * b1 - d12 * b2) / det, (d11 * b2 - d12 * b1) / det)
        v = tuple(_fourth_order_v(self.gains, q[i] - r.q[i], dq[i] - r.dq[i], a[i] - r.ddq[i],
                                  j[i] - r.d3q[i], r.d4q[i]) for i in (0, 1))
        _, _, dds = m.spring_torque_jet(q, dq, a, j, v)
        Jr = m.Jr
        return (Jr / K * dds[0] + Jr * a[0] + K * (th1 - q1),
                Jr / K * dds[1] + Jr * a[1] + K * (th2 - q2))


class RotorFL:
    """Controller 2: rotor angles as outputs, relative degree 2 (paper eqs. 22–23).

    tau = Jr·v + K·(th − q), v = θ̈_d − kd·(θ̇ − θ̇_d) − kp·(th − th_d), with th_d from the
    flexible model's inverse dynamics along the path (fjr_controller.reference).
    """

    def __init__(self, model, reference, gains):
        self.model, self.reference = model, reference
        self.kp, self.kd = gains
        self._table = (rotor_reference_table(model.robot, model.payload, reference)
                       if isinstance(reference, CachedReference) else {})

    def torque(self, t, x):
        """Torque [N·m] at time t [s] and state x."""
        rr = self._table.get(t) or rotor_reference(self.model, self.reference(t))
        q1, q2, th1, th2, _, _, dth1, dth2 = x
        K, Jr, kp, kd = self.model.K, self.model.Jr, self.kp, self.kd
        v1 = rr.ddth[0] - kd * (dth1 - rr.dth[0]) - kp * (th1 - rr.th[0])
        v2 = rr.ddth[1] - kd * (dth2 - rr.dth[1]) - kp * (th2 - rr.th[1])
        return Jr * v1 + K * (th1 - q1), Jr * v2 + K * (th2 - q2)


class JointFL:
    """Controller 3: each joint linearized on its own 4-state model D_ii·q̈_i + K·(q_i − th_i) = 0.

    D_ii at the current configuration, taken as constant: q̈_i ≈ K·(th_i − q_i)/D_ii,
    q⃛_i ≈ K·(θ̇_i − q̇_i)/D_ii, tau_i = Jr·D_ii·v_i/K + Jr·q̈_i + K·(th_i − q_i).
    """

    def __init__(self, model, reference, gains):
        self.model, self.reference, self.gains = model, reference, tuple(gains)

    def torque(self, t, x):
        """Torque [N·m] at time t [s] and state x."""
        r = self.reference(t)
        s = State(*x)
        d11, _, d22 = self.model.mass_matrix(s.q2)
        K, Jr = self.model.K, self.model.Jr
        out = []
        for i, (dii, q, th, dq, dth) in enumerate(((d11, s.q1, s.th1, s.dq1, s.dth1),
                                                   (d22, s.q2, s.th2, s.dq2, s.dth2))):
            spring = K * (th - q)
            a = spring / dii
            j = K * (dth - dq) / dii
            v = _fourth_order_v(self.gains, q - r.q[i], dq - r.dq[i], a - r.ddq[i],
                                j - r.d3q[i], r.d4q[i])
            out.append(Jr * dii * v / K + Jr * a + spring)
        return tuple(out)


class Feedforward:
    """Open-loop baseline: tau = (D(q_d) + Jr·I)·q̈_d + c(q_d, q̇_d), the rigid inverse dynamics."""

    def __init__(self, model, reference, gains=()):
        self.model, self.reference = model, reference

    def torque(self, t, x):
        """Torque [N·m] at time t [s]; the state is not used."""
        r = self.reference(t)
        return self.model.rigid_inverse_dynamics(r.q, r.dq, r.ddq)


LAWS = {'link_fl': LinkFL, 'rotor_fl': RotorFL, 'joint_fl': JointFL, 'feedforward': Feedforward}


def make_law(method, model, reference, gains):
    """The control law `method` (a key of LAWS) on the controller's model."""
    return LAWS[method](model, reference, gains)
