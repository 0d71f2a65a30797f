"""Cartesian tasks for any arm: numerical inverse kinematics, its jets, tracking and refusals.

References: the analytic inverse of the planar two-link arm (fjr_sim.kinematics, itself checked
against sympy in test_kinematics.py) on the paper's path; the closed-form inverse of the planar
3-joint arm with position and orientation (wrist point w = p − l3·(cos φ, sin φ), the two-link
inverse to w, q3 = φ − q1 − q2), with its jets from the same two-link recursion; the standard-DH
product of config/make_urdfs.py's PUMA 560 table for the tool pose; Richardson-extrapolated
central differences of the IK's own positions for the derivatives; the first stationarity
condition of the nearest-point rule, Zᵀ·(q − q_s) = 0; and scans of the closed form for where a
path must be refused. Every tolerance is stated with what it was measured at.
"""

from dataclasses import replace
import math

from conftest import REPO
import numpy as np
import pytest
from reference.dh_chain import dh_pose
from reference.presets import make_urdfs

from fjr_controller.trial import run_trial
from fjr_sim import robot as robots
from fjr_sim.clock import sample_count, sample_time
from fjr_sim.coordinates import COORDINATES
from fjr_sim.ik import arm_pose
from fjr_sim.kinematics import cos_sin_jets, inverse_jet
from fjr_sim.params import ConfigError, load_config
from fjr_sim.path import PathError, TaskPath
from fjr_sim.reference import CachedReference, desired_path, path_reference

PERIOD_NS = 1_000_000
PLANAR3 = REPO / 'config' / 'planar3_cartesian.yaml'
PUMA = REPO / 'config' / 'puma560_cartesian.yaml'
LENGTHS = make_urdfs().PLANAR3['lengths']


@pytest.fixture(scope='module')
def planar3():
    """config/planar3_cartesian.yaml: x, y and yaw of the vertical 3-joint arm."""
    return load_config(PLANAR3)


@pytest.fixture(scope='module')
def puma():
    """config/puma560_cartesian.yaml: all six coordinates of the PUMA 560's tool0."""
    return load_config(PUMA)


def reference_of(config, spec=None):
    """The CachedReference of config's path (or `spec`) at 1 kHz, built anew."""
    spec = spec or config.path
    return CachedReference(desired_path(spec, config.robot), config.robot, PERIOD_NS)


def minimum_jerk(x0, delta, duration=5.0):
    """Coefficients of x0 + Δ·(10τ³ − 15τ⁴ + 6τ⁵), τ = t/T, ascending powers of t."""
    return (x0, 0.0, 0.0, 10.0 * delta / duration ** 3, -15.0 * delta / duration ** 4,
            6.0 * delta / duration ** 5)


def planar3_closed_form(x_jet, y_jet, phi_jet, elbow=1.0):
    """Jets (3 × 5 × k) of the planar 3-joint arm's joints for the tip jets (x, y, φ).

    The wrist point w = (x − l3·cos φ, y − l3·sin φ) and its jets; (q1, q2) the two-link
    inverse to w with its analytic jets (fjr_sim.kinematics.inverse_jet); q3 = φ − q1 − q2.
    """
    l1, l2, l3 = LENGTHS
    c, s = cos_sin_jets(tuple(phi_jet))
    wx = tuple(a - l3 * b for a, b in zip(x_jet, c))
    wy = tuple(a - l3 * b for a, b in zip(y_jet, s))
    q1, q2 = inverse_jet(l1, l2, wx, wy, elbow)
    q3 = tuple(p - a - b for p, a, b in zip(phi_jet, q1, q2))
    return np.array([q1, q2, q3])


def path_jets(spec, t):
    """The path's own coordinate jets at t: (5, m, k), polynomials by numpy."""
    out = []
    for c in spec.coordinates:
        coefficients = getattr(spec, c)
        out.append([np.polynomial.polynomial.polyval(
            t, np.polynomial.polynomial.polyder(coefficients, k)) if k < len(coefficients)
            else np.zeros_like(t) for k in range(5)])
    return np.array(out).transpose(1, 0, 2)


# -- against closed forms ---------------------------------------------------------------------

def test_numerical_ik_is_the_analytic_paper_path(paper_config):
    """The paper's path by numerical IK (path.seed_q given) = its analytic inverse, to 1e-12.

    Every sample of the 5 s at 1 kHz, every order q … q⁗ (measured worst 7e-16 rad/sⁿ), the
    desired tips (exactly) and rotations (4e-16); the analytic path (no seed_q) stays the
    CartesianPath.
    """
    analytic = path_reference(paper_config.path, paper_config.robot, PERIOD_NS)
    assert not isinstance(analytic.path, TaskPath)
    seed = tuple(analytic.R[:2, 0] + np.array([0.2, -0.1]))
    numeric = reference_of(paper_config, replace(paper_config.path, seed_q=seed))
    assert isinstance(numeric.path, TaskPath)
    np.testing.assert_allclose(numeric.R, analytic.R, rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(numeric.tips, analytic.tips, rtol=0.0, atol=1e-15)
    np.testing.assert_allclose(numeric.rotations, analytic.rotations, rtol=0.0, atol=1e-15)


def test_planar3_ik_is_its_closed_form_with_orientation(planar3):
    """x, y, yaw of the vertical 3-joint arm: the IK jets = the closed form's at every sample.

    Orders 0 … 4 to 1e-12 rad/sⁿ (measured worst 7e-15, q⁗); the joints are those of the seed's
    elbow (q2 > 0), and the forward kinematics of q_d is the path (1e-14 m, rad).
    """
    reference = reference_of(planar3)
    t = reference.times
    x = path_jets(planar3.path, t)
    expected = planar3_closed_form(x[:, 0], x[:, 1], x[:, 2])  # (3, 5, k)
    got = reference.R.reshape(5, 3, -1).transpose(1, 0, 2)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-12)
    pose = arm_pose(robots.robot_chain(planar3.robot))
    for k in range(0, len(t), 250):
        c = pose.pose(got[:, 0, k])[0]
        np.testing.assert_allclose(c[[0, 1, 5]], x[0, :, k], rtol=0.0, atol=1e-14)


def dh_tool_pose(q):
    """The PUMA 560's tool0 (4 × 4) at q by the standard-DH product and the 0.1 m tool."""
    tool = np.eye(4)
    tool[2, 3] = make_urdfs().PUMA_TOOL
    return dh_pose(make_urdfs().PUMA560, q) @ tool


def fixed_axis_angles(R):
    """(roll, pitch, yaw) of R = Rz(yaw)·Ry(pitch)·Rx(roll), written out here."""
    return (math.atan2(R[2, 1], R[2, 2]), math.asin(-R[2, 0]), math.atan2(R[1, 0], R[0, 0]))


def test_puma_pose_against_the_dh_product():
    """The tool pose c(q) and R(q) of the URDF = the DH table's, at 50 seeded configurations.

    Positions to 1e-14 m, rotations to 1e-14, the fixed-axis angles to 1e-12 rad (away from
    pitch = ±90°: |cos pitch| > 0.1 at these draws).
    """
    config = load_config(REPO / 'config' / 'puma560.yaml')
    pose = arm_pose(robots.robot_chain(config.robot))
    rng = np.random.default_rng(17)
    qs = rng.uniform(-math.pi, math.pi, (50, 6))
    positions, rotations = pose.frames(qs)
    for q, p, R in zip(qs, positions, rotations):
        T = dh_tool_pose(q)
        np.testing.assert_allclose(p, T[:3, 3], rtol=0.0, atol=1e-14)
        np.testing.assert_allclose(R, T[:3, :3], rtol=0.0, atol=1e-14)
        if math.hypot(T[0, 0], T[1, 0]) > 0.1:
            c = pose.pose(q)[0]
            np.testing.assert_allclose(c[3:], fixed_axis_angles(T[:3, :3]), rtol=0.0,
                                       atol=1e-12)


def test_puma_ik_reaches_the_tool_poses(puma):
    """The PUMA's IK joints put tool0 at the path's pose at every sample (DH product, 1e-12).

    Angles compared through their rotation: R_dh(q_d(t)) against Rz(yaw)·Ry(pitch)·Rx(roll) of
    the path (roll runs through ±π, where atan2 wraps). Measured worst 4e-16.
    """
    reference = reference_of(puma)
    x = path_jets(puma.path, reference.times)[0]
    for k in range(0, len(reference.times), 100):
        T = dh_tool_pose(reference.R[:6, k])
        np.testing.assert_allclose(T[:3, 3], x[:3, k], rtol=0.0, atol=1e-12)
        roll, pitch, yaw = x[3:, k]
        np.testing.assert_allclose(T[:3, :3], rotation(roll, pitch, yaw), rtol=0.0, atol=1e-12)
    np.testing.assert_allclose(reference.tips, x[:3].T, rtol=0.0, atol=0.0)


def rotation(roll, pitch, yaw):
    """Rz(yaw)·Ry(pitch)·Rx(roll)."""
    cr, sr, cp, sp, cy, sy = (math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch),
                              math.cos(yaw), math.sin(yaw))
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return Rz @ Ry @ Rx


# -- derivatives against finite differences of the positions ----------------------------------

def _central(q, n, h):
    """n-th central difference (second-order accurate) of q(t + j·h), j = −2 … 2 (5 × …)."""
    m2, m1, z, p1, p2 = q
    if n == 1:
        return (p1 - m1) / (2.0 * h)
    if n == 2:
        return (p1 - 2.0 * z + m1) / h ** 2
    if n == 3:
        return (p2 - 2.0 * p1 + 2.0 * m1 - m2) / (2.0 * h ** 3)
    return (p2 - 4.0 * p1 + 6.0 * z - 4.0 * m1 + m2) / h ** 4


# Step per order of the Richardson-extrapolated differences: truncation O(h⁴·q⁽ⁿ⁺⁴⁾), rounding
# ≈ 16·1e-15/(h/2)ⁿ for order 4 (the positions are converged to ~1e-15 rad); these steps balance
# the two on the paths below.
STEPS = {1: 1e-3, 2: 1e-2, 3: 4e-2, 4: 4e-2}


def fd_errors(path, t, steps=STEPS):
    """Per order 1 … 4: max |jet − differences of the IK positions| at times t, relative.

    Relative to the largest |jet| of that order at those times; the differences are
    Richardson-extrapolated central differences with `steps`.
    """
    worst = {}
    for n, h in steps.items():
        offsets = np.arange(-2, 3)
        q = {}
        for step in (h, h / 2.0):
            times = (t[:, None] + offsets[None, :] * step).reshape(-1)
            fresh = TaskPath(path.spec, path.chain)  # positions only: a new continuation
            q[step] = fresh.jets(times)[0].reshape(-1, len(t), 5).transpose(2, 0, 1)
        numeric = (4.0 * _central(q[h / 2.0], n, h / 2.0) - _central(q[h], n, h)) / 3.0
        jets = TaskPath(path.spec, path.chain).jets(t)
        worst[n] = float(np.max(np.abs(jets[n] - numeric)) / np.max(np.abs(jets[n])))
    return worst


def test_puma_jets_against_finite_differences(puma):
    """q̇ … q⁗ of the PUMA's IK = differences of its own IK positions (Richardson), at 12 times.

    Relative tolerances 5e-11, 1e-8, 3e-6, 2e-5 (about 10× the measured 5e-12, 7e-10, 3e-7,
    1.4e-6; the largest |q⁽ⁿ⁾| are 0.37, 0.25, 0.51, 0.61 rad/sⁿ).
    """
    path = desired_path(puma.path, puma.robot)
    worst = fd_errors(path, np.linspace(0.3, 4.7, 12))
    assert worst[1] < 5e-11 and worst[2] < 1e-8 and worst[3] < 3e-6 and worst[4] < 2e-5, worst


def waypoints(config):
    """config/planar3_cartesian.yaml's arm through 4 timed tool poses (x, y, yaw)."""
    return replace(config.path, x=(), y=(), yaw=(), waypoints=(
        ('t', (0.0, 1.5, 3.0, 5.0)), ('x', (0.85, 0.9, 1.0, 1.0)),
        ('y', (-0.59, -0.3, 0.0, 0.24)), ('yaw', (0.1, 0.3, 0.2, 0.5))))


def test_waypoints_pass_through_their_poses_at_rest_at_both_ends(planar3):
    """The waypoint path goes through its poses, from rest to rest, as the closed form does.

    At each waypoint's time the tool is at its pose (1e-12 m, rad); at the start and the end
    every derivative of the joints is 0 (1e-10 rad/sⁿ: the spline's end conditions, rounded;
    measured 4e-13); the jets are the closed form's of the spline (1e-12; measured 4e-14).
    """
    spec = waypoints(planar3)
    reference = reference_of(planar3, spec)
    pose = arm_pose(robots.robot_chain(planar3.robot))
    points = dict(spec.waypoints)
    for i, t in enumerate(points['t']):
        k = round(t * 1e9 / PERIOD_NS)
        c = pose.pose(reference.R[:3, k])[0]
        np.testing.assert_allclose(c[[0, 1, 5]], [points[a][i] for a in ('x', 'y', 'yaw')],
                                   rtol=0.0, atol=1e-12)
    for k in (0, -1):
        assert np.max(np.abs(reference.R[3:, k])) < 1e-10
    path = reference.path
    x = path.targets.jets(reference.times)
    expected = planar3_closed_form(x[:, 0], x[:, 1], x[:, 2])
    got = reference.R.reshape(5, 3, -1).transpose(1, 0, 2)
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-12)


def test_waypoint_jets_against_finite_differences(planar3):
    """The waypoint path's jets = differences of its IK positions, at its knots too.

    Relative tolerances 5e-11, 2e-7, 1e-4, 2e-4 (about 10× the measured 6e-12, 2e-8, 1.1e-5,
    2e-5: the spline's higher derivatives are large, its snap up to 15 rad/s⁴).
    """
    path = desired_path(waypoints(planar3), planar3.robot)
    worst = fd_errors(path, np.array([0.4, 1.5, 2.2, 3.0, 3.9, 4.6]))
    assert worst[1] < 5e-11 and worst[2] < 2e-7 and worst[3] < 1e-4 and worst[4] < 2e-4, worst


# -- redundancy: the nearest joint angles -----------------------------------------------------

def test_a_redundant_arm_takes_the_joint_angles_nearest_to_the_seed(planar3):
    """x, y alone on the 3-joint arm: on the path (1e-12 m), stationary for |q − q_s|².

    The rule's first-order condition: q − q_s has no component in J's null space,
    Zᵀ·(q − q_s) = 0 (1e-12 rad; Z from numpy's SVD of J = ∂(x, y)/∂q); and it is the nearest
    point near it: |q − q_s| grows along the path's self-motion both ways (checked by moving
    1e-3 rad along Z and back onto the path with the closed form). Jets against differences.
    """
    spec = replace(planar3.path, yaw=())
    reference = reference_of(planar3, spec)
    pose = arm_pose(robots.robot_chain(planar3.robot))
    seed = np.array(spec.seed_q)
    x = path_jets(spec, reference.times)[0]
    for k in range(0, len(reference.times), 500):
        q = reference.R[:3, k]
        c, J = pose.pose(q)
        np.testing.assert_allclose(c[:2], x[:, k], rtol=0.0, atol=1e-12)
        Z = np.linalg.svd(J[:2])[2][2:]  # (1 × 3)
        assert np.max(np.abs(Z @ (q - seed))) < 1e-12
        phi = float(np.sum(q))
        for step in (-1e-3, 1e-3):
            moved = planar3_closed_form(*(np.array([[v]]) for v in (x[0, k], x[1, k],
                                                                    phi + step)))[:, 0, 0]
            assert np.linalg.norm(moved - seed) > np.linalg.norm(q - seed)
    worst = fd_errors(reference.path, np.linspace(0.5, 4.5, 5))  # measured as the PUMA's
    assert worst[1] < 5e-11 and worst[2] < 1e-8 and worst[3] < 3e-6 and worst[4] < 2e-5, worst


def self_motion(x, y, phi):
    """(q, unit normal N toward the centre of curvature, radius r [rad]) of a self-motion.

    The 3-joint arm's self-motion q(φ) with the tip at (x, y): the closed form's q, dq/dφ and
    d²q/dφ² (its jets in φ); the curvature κ is the part of q'' normal to q', over |q'|².
    """
    jets = planar3_closed_form(*(np.array([[v], [0.0], [0.0]]) for v in (x, y)),
                               np.array([[phi], [1.0], [0.0]]))[:, :, 0]
    q, d1, d2 = jets[:, 0], jets[:, 1], jets[:, 2]
    tangent = d1 / np.linalg.norm(d1)
    kappa = (d2 - (d2 @ tangent) * tangent) / (d1 @ d1)
    return q, kappa / np.linalg.norm(kappa), 1.0 / np.linalg.norm(kappa)


@pytest.mark.parametrize('s', [0.9, 0.97])
def test_a_nearest_point_about_to_branch_is_refused(planar3, s):
    """The seed on the normal of the self-motion at s × its radius of curvature r.

    The distance to the seed along the self-motion has the second derivative 1 − s there (per
    arc length): the reduced Hessian's least eigenvalue. At s = 0.9 (0.1 > the margin 0.05) the
    rule takes that point (1e-12 rad) and measures 0.1 (1e-9); at s = 0.97 (0.03) the path is
    refused at t = 0, naming 0.03. The tip at (0.4, 0.2) m, φ = −2.3 rad, where r = 0.46 rad.
    """
    q0, normal, radius = self_motion(0.4, 0.2, -2.3)
    seed = q0 + s * radius * normal
    spec = replace(planar3.path, x=(0.4,), y=(0.2,), yaw=(), seed_q=tuple(seed), duration=0.01)
    if s < 0.95:
        reference = reference_of(planar3, spec)
        np.testing.assert_allclose(reference.R[:3, 0], q0, rtol=0.0, atol=1e-12)
        _, curvature = reference.path.solver.measures(q0, seed)
        assert curvature == pytest.approx(1.0 - s, abs=1e-9)
        return
    with pytest.raises(PathError, match=r'at t = 0 s, pose \(x = 0\.4 m, y = 0\.2 m\): the joint '
                                        r'angles nearest to path\.seed_q are not a strict nearest '
                                        r'point .* the least eigenvalue of the reduced Hessian is '
                                        r'0\.03, not above path\.singularity_margin = 0\.05'):
        reference_of(planar3, spec)


# -- tracking ---------------------------------------------------------------------------------

@pytest.mark.parametrize(('config', 'tip', 'turn'), [
    (PLANAR3, 0.3e-6, 2e-6),  # measured 0.083 µm, 0.58 µrad (poles −30 s⁻¹, 1 kHz)
    (PUMA, 0.5e-6, 2e-4),  # measured 0.27 µm, 0.11 mrad (poles −40 s⁻¹, 1 kHz)
], ids=('planar3', 'puma560'))
def test_link_fl_tracks_a_cartesian_path_with_orientation(config, tip, turn):
    """link_fl with an exact model and no payload follows the tool pose; the trial passes.

    The tip within `tip` [m] of the path and the frame within `turn` [rad] of its orientation:
    what is left is the zero-order hold's error, first order in the period.
    """
    trial = run_trial(load_config(config), 0.0)
    assert trial.complete and not trial.diverged
    assert np.max(trial.tip_error) < tip
    assert np.max(trial.orientation_error) < turn
    assert np.max(trial.utilization) < 1.0


def test_orientation_error_is_the_angle_between_the_frames(planar3):
    """A trial's orientation error is the angle from the desired frame to the true one.

    The planar arm's frame turns about z only: the angle is |Σq − Σq_d| (1e-8 relative, 1e-14
    rad). The PUMA's joint-path preset (orientation errors up to 0.05 rad at poles −10 s⁻¹):
    arccos((tr(R_dᵀ·R) − 1)/2) of the DH product's rotations of q and q_d where the angle is
    above 1e-4 rad (arccos loses ~1e-16/θ there), 1e-9 relative.
    """
    trial = run_trial(planar3, 0.5)
    reference = path_reference(planar3.path, planar3.robot, PERIOD_NS)
    turned = np.abs(np.sum(trial.state[:, :3] - reference.R[:3, :len(trial.t)].T, axis=1))
    np.testing.assert_allclose(trial.orientation_error, turned, rtol=1e-8, atol=1e-14)
    config = load_config(REPO / 'config' / 'puma560.yaml')
    trial = run_trial(config, 0.0)
    reference = path_reference(config.path, config.robot, PERIOD_NS)
    checked = 0
    for k in range(0, len(trial.t), 50):
        R = dh_tool_pose(trial.state[k, :6])[:3, :3]
        R_d = dh_tool_pose(reference.R[:6, k])[:3, :3]
        angle = math.acos(min(1.0, 0.5 * (np.trace(R_d.T @ R) - 1.0)))
        if angle > 1e-4:
            assert trial.orientation_error[k] == pytest.approx(angle, rel=1e-9)
            checked += 1
    assert checked > 50


# -- refusals ---------------------------------------------------------------------------------

def first_sample(spec, bad):
    """(t, k) of the first control sample where bad(t) holds, scanning the closed form."""
    for k in range(sample_count(spec.duration, PERIOD_NS) + 1):
        t = sample_time(k, PERIOD_NS)
        if bad(t):
            return t
    return None


def wrist_distance(spec, t):
    """|w| of the planar 3-joint arm's wrist point at t for a path of x, y, yaw."""
    x, y, phi = path_jets(spec, np.array([t]))[0, :, 0]
    return math.hypot(x - LENGTHS[2] * math.cos(phi), y - LENGTHS[2] * math.sin(phi))


def test_a_path_out_of_reach_is_refused_naming_time_and_pose(planar3):
    """A path leaving the workspace is refused at its first sample out of reach, with its pose.

    x runs on until the wrist point |w| is beyond l1 + l2 (the closed form's scan); no
    singularity margin, so that nothing refuses it earlier.
    """
    spec = replace(planar3.path, x=minimum_jerk(0.85, 0.6), singularity_margin=0.0)
    reach = LENGTHS[0] + LENGTHS[1]
    t = first_sample(spec, lambda t: wrist_distance(spec, t) > reach)
    assert t is not None
    x, y, yaw = path_jets(spec, np.array([t]))[0, :, 0]
    with pytest.raises(PathError, match='out of the workspace') as error:
        reference_of(planar3, spec)
    assert f'at t = {t:.6g} s, pose (x = {x:.6g} m, y = {y:.6g} m, yaw = {yaw:.6g} rad)' in str(
        error.value), str(error.value)


def test_a_path_near_a_singular_pose_is_refused_naming_time_and_pose(planar3):
    """Towards the stretched arm: refused at the first sample whose σ_min(W·J) ≤ the margin.

    σ_min by numpy's SVD of the closed-form Jacobian of (x, y, φ) at the closed-form joints,
    position rows over the reach 1.2 m.
    """
    spec = replace(planar3.path, x=minimum_jerk(0.85, 0.6))
    l1, l2, l3 = LENGTHS

    def sigma(t):
        x = path_jets(spec, np.array([t]))
        q = planar3_closed_form(x[:, 0], x[:, 1], x[:, 2])[:, 0, 0]
        a = np.cumsum(q)
        J = np.array([[-sum(length * math.sin(a[j]) for j, length in enumerate(LENGTHS)
                            if j >= i) for i in range(3)],
                      [sum(length * math.cos(a[j]) for j, length in enumerate(LENGTHS)
                           if j >= i) for i in range(3)], [1.0, 1.0, 1.0]])
        J[:2] /= l1 + l2 + l3
        return np.linalg.svd(J, compute_uv=False)[-1]

    t = first_sample(spec, lambda t: not wrist_distance(spec, t) < l1 + l2 or sigma(t) <= 0.05)
    assert t is not None and wrist_distance(spec, t) < l1 + l2  # singular before out of reach
    with pytest.raises(PathError, match='too close to a singular pose') as error:
        reference_of(planar3, spec)
    assert f'at t = {t:.6g} s, pose (x = ' in str(error.value), str(error.value)
    assert 'path.singularity_margin = 0.05' in str(error.value)


def test_a_pose_at_pitch_90_degrees_is_refused(puma):
    """The PUMA's pitch driven to 90° (roll and yaw not defined there) is refused.

    At the first sample with |cos pitch| ≤ 0.05 (the cosine of the path's pitch polynomial,
    which the IK follows), naming |cos pitch| and the time.
    """
    spec = replace(puma.path, pitch=minimum_jerk(0.0, math.pi / 2))
    t = first_sample(spec, lambda t: abs(math.cos(float(np.polynomial.polynomial.polyval(
        t, spec.pitch)))) <= 0.05)
    assert t is not None
    with pytest.raises(PathError, match=r'\|cos pitch\| = .* is not above path.singularity_margin'
                       ) as error:
        reference_of(puma, spec)
    assert f'at t = {t:.6g} s' in str(error.value), str(error.value)


def test_an_arm_with_fewer_joints_than_coordinates_is_refused(paper_config):
    """The paper's 2-joint arm asked for x, y and yaw: refused, naming what it cannot follow."""
    spec = replace(paper_config.path, yaw=(0.7,), seed_q=(0.5, 1.2))
    with pytest.raises(ConfigError, match=r'the path constrains 3 coordinates the arm can move '
                                          r'\(x, y, yaw\) but the arm has 2 joints: it cannot '
                                          r'follow yaw as well as x, y'):
        desired_path(spec, paper_config.robot)


def test_a_coordinate_the_arm_cannot_move_stays_at_its_value(planar3):
    """The planar arm's z: its value 0 m is accepted, any other refused.

    z = 0 changes nothing (the same jets, exactly); z = 0.1 m is refused, naming path.z, the
    time and the arm's value; z rising from 0 at its first sample beyond 1e-9 m (t = 1 ms).
    """
    with_z = reference_of(planar3, replace(planar3.path, z=(0.0,)))
    np.testing.assert_array_equal(with_z.R, reference_of(planar3).R)
    assert with_z.path.fixed == ('z',) and with_z.path.free == ('x', 'y', 'yaw')
    with pytest.raises(PathError, match=r'path\.z at t = 0 s is 0\.1 m, but the arm cannot move '
                                        r'its tip frame in z: it stays at 0 m'):
        reference_of(planar3, replace(planar3.path, z=(0.1,)))
    rising = replace(planar3.path, z=(0.0, 0.01))
    with pytest.raises(PathError, match=r'path\.z at t = 0\.001 s is 1e-05 m'):
        reference_of(planar3, rising)


def test_the_immovable_coordinates_of_each_preset():
    """z, roll, pitch for the planar arms; none for the PUMA."""
    for name, expected in (('paper.yaml', ('z', 'roll', 'pitch')),
                           ('planar3_vertical.yaml', ('z', 'roll', 'pitch')),
                           ('puma560.yaml', ())):
        config = load_config(REPO / 'config' / name)
        assert arm_pose(robots.robot_chain(config.robot)).immovable == expected, name


@pytest.mark.parametrize(('points', 'message'), [
    ({'t': (0.0, 2.0, 1.0, 5.0), 'x': (0.85, 0.9, 1.0, 1.0)},
     r'path\.waypoints\.t is not increasing: t\[2\] = 1 s comes after t\[1\] = 2 s'),
    ({'t': (0.0, 2.0, 2.0, 5.0), 'x': (0.85, 0.9, 1.0, 1.0)},
     r'path\.waypoints\.t is not increasing: t\[2\] = 2 s comes after t\[1\] = 2 s'),
    ({'t': (0.5, 5.0), 'x': (0.85, 1.0)}, r'runs from 0\.5 s to 5 s; it must run from 0 to '
                                           r'path\.duration = 5 s'),
    ({'t': (0.0, 4.0), 'x': (0.85, 1.0)}, r'runs from 0 s to 4 s'),
    ({'t': (0.0, 5.0), 'x': (0.85,)}, r'path\.waypoints\.x has 1 values for the 2 times'),
    ({'t': (0.0, 5.0), 'w': (0.85, 1.0)}, r'path\.waypoints\.w is not a coordinate'),
    ({'x': (0.85, 1.0)}, r'path\.waypoints needs t'),
    ({'t': (0.0, 5.0)}, r'path\.waypoints gives no coordinate'),
    ({'t': (5.0,), 'x': (1.0,)}, r'needs at least 2 times'),
])
def test_bad_waypoints_are_refused_naming_why(planar3, points, message):
    """Waypoints not timed increasingly from 0 to T, or not poses, are refused by PathSpec."""
    with pytest.raises(ConfigError, match=message):
        replace(planar3.path, x=(), y=(), yaw=(), waypoints=tuple(points.items()))


def test_polynomials_and_waypoints_together_are_refused(planar3):
    """A cartesian path is polynomials or waypoints, not both."""
    with pytest.raises(ConfigError, match=r'path\.x and path\.waypoints are both given'):
        replace(planar3.path, waypoints=(('t', (0.0, 5.0)), ('z', (0.0, 0.0))))


def test_seed_q_must_give_every_joint(planar3):
    """path.seed_q of 2 angles for the 3-joint arm: refused naming the joints."""
    with pytest.raises(ConfigError, match=r'path\.seed_q has 2 values; the arm has 3 joints '
                                          r'\(joint1, joint2, joint3\)'):
        desired_path(replace(planar3.path, seed_q=(0.1, 0.2)), planar3.robot)


def test_a_start_no_joint_angles_reach_is_refused_at_t_0(planar3):
    """The tip 2 m from the base (the arm reaches 1.2 m): refused at t = 0 with the pose."""
    spec = replace(planar3.path, x=(2.0,), y=(0.0,), yaw=(0.0,))
    with pytest.raises(PathError, match=r'at t = 0 s, pose \(x = 2 m, y = 0 m, yaw = 0 rad\): '
                                        r'no joint angles near path\.seed_q reach it'):
        reference_of(planar3, spec)


def test_x_and_y_alone_on_another_arm_need_a_seed(planar3):
    """The polynomials x, y alone on the 3-joint arm, no seed_q: refused, saying what to give."""
    spec = replace(planar3.path, yaw=(), seed_q=())
    with pytest.raises(ConfigError, match=r'has 3 joints\. Use path\.type = joint, or give '
                                          r'path\.seed_q'):
        desired_path(spec, planar3.robot)


# -- the cached reference ---------------------------------------------------------------------

def test_between_samples_the_reference_continues_from_the_sample_before(puma):
    """CachedReference.column off the grid = a fresh path solved there from its start.

    To 1e-12: the same Newton fixed point from two warm starts (measured 5e-14, in q⁗).
    """
    reference = reference_of(puma, replace(puma.path, duration=0.5))
    t = 0.2374
    column = reference.column(t)
    fresh = TaskPath(reference.path.spec, reference.path.chain).jets(np.array([t]))
    np.testing.assert_allclose(column, fresh.reshape(-1), rtol=0.0, atol=1e-12)


def test_time_scaled_paths_keep_their_geometry(planar3):
    """PathSpec.time_scaled: the polynomials and the waypoint times at t·T0/T (1e-15)."""
    slow = planar3.path.time_scaled(10.0)
    for t in np.linspace(0.0, 10.0, 21):
        np.testing.assert_allclose(path_jets(slow, np.array([t]))[0],
                                   path_jets(planar3.path, np.array([t / 2.0]))[0],
                                   rtol=0.0, atol=1e-15)
    scaled = waypoints(planar3).time_scaled(2.5)
    assert dict(scaled.waypoints)['t'] == (0.0, 0.75, 1.5, 2.5)
    assert scaled.coordinates == ('x', 'y', 'yaw') == tuple(
        c for c in COORDINATES if c in dict(scaled.waypoints))
