"""Reference rigid-link dynamics of a URDF arm from Pinocchio 4.1 (PyPI `pin`).

The payload is a body fixed to `tip_frame` with mass mp [kg], its centre of mass at `com` [m]
in that frame and the inertia mp·diag(ρ²) [kg·m²] about it along the frame's axes (ρ one radius
of gyration or three), added to the inertia of the joint that carries the frame (Pinocchio
lumps fixed-joint links into it, as fjr's model does) by Pinocchio's own Inertia and SE3.act.
Vectors are in the order of `joints` [rad, rad/s, N·m]; gravity [m/s²] is in the base frame.
"""

import numpy as np
import pinocchio as pin


class PinocchioArm:
    """Pinocchio model (constant) and data (workspace) of a URDF arm with a tip payload."""

    def __init__(self, urdf, joints, tip_frame, gravity, payload=0.0, gyration=0.0,
                 com=(0.0, 0.0, 0.0)):
        model = pin.buildModelFromUrdf(str(urdf))
        names = tuple(model.names[i] for i in range(1, model.njoints))
        n = len(joints)
        if names != tuple(joints) or model.nq != n or model.nv != n:
            raise ValueError(f'joints {tuple(joints)} do not match the Pinocchio model of {urdf}: '
                             f'{names}, nq = {model.nq}, nv = {model.nv} (expected {n} each)')
        if not model.existFrame(tip_frame):
            raise ValueError(f'tip_frame {tip_frame!r} is not a frame of {urdf}')
        model.gravity.linear = np.asarray(gravity, dtype=float)
        self.tip_id = model.getFrameId(tip_frame)
        frame = model.frames[self.tip_id]
        self.tip_joint = frame.parentJoint  # index in model.joints (0 is the universe)
        self.tip_placement = frame.placement  # tip_frame in that joint's frame
        radii = np.broadcast_to(np.asarray(gyration, dtype=float), (3,))
        body = pin.Inertia(payload, np.asarray(com, dtype=float), payload * np.diag(radii ** 2))
        model.inertias[self.tip_joint] = (model.inertias[self.tip_joint]
                                          + self.tip_placement.act(body))
        self.model, self.data = model, model.createData()
        free = model.copy()
        free.gravity.linear = np.zeros(3)
        self._free, self._free_data = free, free.createData()
        self.n = n

    def mass_matrix(self, q):
        """M(q) [kg·m²] by CRBA (which fills the upper triangle), symmetrized."""
        M = pin.crba(self.model, self.data, np.asarray(q, float))
        return np.triu(M) + np.triu(M, 1).T

    def bias(self, q, dq):
        """Velocity terms c(q, q̇) [N·m]: RNEA with zero acceleration and no gravity."""
        return pin.rnea(self._free, self._free_data, np.asarray(q, float),
                        np.asarray(dq, float), np.zeros(self.n)).copy()

    def gravity(self, q):
        """Gravity torques g(q) [N·m]."""
        return pin.computeGeneralizedGravity(self.model, self.data, np.asarray(q, float)).copy()

    def inverse_dynamics(self, q, dq, ddq):
        """Spring torque s = K·(θ − q) = M·q̈ + c + g of the elastic arm [N·m], by RNEA."""
        q, dq, ddq = (np.asarray(v, float) for v in (q, dq, ddq))
        return pin.rnea(self.model, self.data, q, dq, ddq).copy()

    def inverse_dynamics_rate(self, q, dq, ddq, d3q):
        """ṡ = ∂τ/∂q·q̇ + ∂τ/∂v·q̈ + M·q⃛ [N·m/s] along the jet, from computeRNEADerivatives."""
        q, dq, ddq, d3q = (np.asarray(v, float) for v in (q, dq, ddq, d3q))
        pin.computeRNEADerivatives(self.model, self.data, q, dq, ddq)
        d = self.data
        M = np.triu(d.M) + np.triu(d.M, 1).T
        return d.dtau_dq @ dq + d.dtau_dv @ ddq + M @ d3q

    def forward_dynamics(self, q, dq, tau):
        """q̈ = M⁻¹·(τ − c − g) [rad/s²] by ABA."""
        return pin.aba(self.model, self.data, *(np.asarray(v, float) for v in (q, dq, tau))).copy()

    def tip(self, q):
        """Origin of tip_frame in the base frame [m]."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, float))
        return self.data.oMf[self.tip_id].translation.copy()
