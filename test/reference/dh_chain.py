"""Reference: M(q), g(q) and the last frame of a standard-DH arm from geometric Jacobians.

A_i = Rz(q_i)·Tz(d_i)·Tx(a_i)·Rx(α_i);  M = Σ m_i·Jv_iᵀ·Jv_i + Jω_iᵀ·R_i·I_i·R_iᵀ·Jω_i,
g = −Σ m_i·Jv_iᵀ·g0, with Jv_i, Jω_i the Jacobians of link i's centre of mass. Rows are dicts
with d, a [m], alpha [rad], m [kg], r (COM in DH frame i) [m], I (diagonal about the COM, in DH
frame i) [kg·m²], as in config/make_urdfs.py's PUMA560 table. No URDF is read.
"""

import numpy as np


def _dh(q, d, a, alpha):
    cq, sq, ca, sa = np.cos(q), np.sin(q), np.cos(alpha), np.sin(alpha)
    return np.array([[cq, -sq * ca, sq * sa, a * cq], [sq, cq * ca, -cq * sa, a * sq],
                     [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


def dh_dynamics(table, q, g0=(0.0, 0.0, -9.81)):
    """(M (n×n) [kg·m²], g (n) [N·m], origin of the last DH frame (3) [m]) at q [rad]."""
    n = len(table)
    frames = [np.eye(4)]
    for qi, row in zip(q, table):
        frames.append(frames[-1] @ _dh(qi, row['d'], row['a'], row['alpha']))
    M, g = np.zeros((n, n)), np.zeros(n)
    for i, row in enumerate(table):
        R = frames[i + 1][:3, :3]
        com = frames[i + 1][:3, 3] + R @ np.asarray(row['r'])
        Jv, Jw = np.zeros((3, n)), np.zeros((3, n))
        for j in range(i + 1):
            z, origin = frames[j][:3, 2], frames[j][:3, 3]
            Jv[:, j] = np.cross(z, com - origin)
            Jw[:, j] = z
        inertia = R @ np.diag(row['I']) @ R.T
        M += row['m'] * Jv.T @ Jv + Jw.T @ inertia @ Jw
        g -= row['m'] * Jv.T @ np.asarray(g0)
    return M, g, frames[-1][:3, 3]


def dh_pose(table, q):
    """The last DH frame (4 × 4, in the base frame) of the arm at q [rad]."""
    T = np.eye(4)
    for qi, row in zip(q, table):
        T = T @ _dh(qi, row['d'], row['a'], row['alpha'])
    return T
