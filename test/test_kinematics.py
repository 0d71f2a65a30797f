"""Planar two-link kinematics: IK/FK round trips, Jacobian, analytic IK derivatives.

References: forward kinematics (for the inverse), central finite differences (Jacobian and IK
derivatives), and sympy differentiation of the closed-form inverse kinematics. Seeded randomness.
"""

import math

import numpy as np
import pytest
import sympy as sp

from fjr_sim.kinematics import KinematicsError, forward, inverse, inverse_jet, jacobian
from fjr_sim.reference import desired_path

ORDER = 4


def _random_arm_point(rng):
    """Random link lengths and a reachable point with |cos q2| ≤ 0.9 (away from singularities)."""
    l1, l2 = rng.uniform(0.3, 1.5, 2)
    cos_q2 = rng.uniform(-0.9, 0.9)
    r = math.sqrt(l1 * l1 + l2 * l2 + 2.0 * l1 * l2 * cos_q2)
    phi = rng.uniform(-math.pi, math.pi)
    return float(l1), float(l2), r * math.cos(phi), r * math.sin(phi)


@pytest.mark.parametrize('elbow', [1.0, -1.0])
def test_inverse_round_trips_with_forward(elbow):
    """forward(inverse(p)) = p to 1e-12 m at 500 random reachable points; sign(q2) = elbow."""
    rng = np.random.default_rng(11)
    for _ in range(500):
        l1, l2, x, y = _random_arm_point(rng)
        q1, q2 = inverse(l1, l2, x, y, elbow)
        assert math.copysign(1.0, q2) == elbow
        assert forward(l1, l2, q1, q2) == pytest.approx((x, y), abs=1e-12)


def test_both_elbows_reach_the_same_point_as_mirror_images():
    """The two IK solutions are mirror images about the line to the point: q2⁻ = −q2⁺."""
    rng = np.random.default_rng(12)
    for _ in range(100):
        l1, l2, x, y = _random_arm_point(rng)
        up, down = inverse(l1, l2, x, y, 1.0), inverse(l1, l2, x, y, -1.0)
        assert down[1] == pytest.approx(-up[1], abs=1e-12)
        bisector = math.atan2(y, x)
        gap = math.remainder(up[0] + down[0] - 2.0 * bisector, 2.0 * math.pi)
        assert gap == pytest.approx(0.0, abs=1e-12)


def test_jacobian_against_finite_differences():
    """Jacobian = central differences of forward (h = 1e-6 rad), tolerance 1e-9 m/rad.

    Truncation error h²/6·|FK⁗| ≲ 5e-13, rounding ≈ 1e-16/h = 1e-10.
    """
    rng = np.random.default_rng(13)
    h = 1e-6
    for _ in range(200):
        l1, l2 = rng.uniform(0.3, 1.5, 2)
        q = rng.uniform(-math.pi, math.pi, 2)
        numeric = np.empty((2, 2))
        for j in range(2):
            dq = np.zeros(2)
            dq[j] = h
            numeric[:, j] = (np.array(forward(l1, l2, *(q + dq)))
                             - np.array(forward(l1, l2, *(q - dq)))) / (2.0 * h)
        np.testing.assert_allclose(jacobian(l1, l2, *q), numeric, rtol=0.0, atol=1e-9)


def _central(f, t, n, h):
    """n-th central difference (second-order accurate) of f at t with step h."""
    if n == 1:
        return (f(t + h) - f(t - h)) / (2.0 * h)
    if n == 2:
        return (f(t + h) - 2.0 * f(t) + f(t - h)) / h ** 2
    if n == 3:
        return (f(t + 2 * h) - 2.0 * f(t + h) + 2.0 * f(t - h) - f(t - 2 * h)) / (2.0 * h ** 3)
    return (f(t + 2 * h) - 4.0 * f(t + h) + 6.0 * f(t) - 4.0 * f(t - h) + f(t - 2 * h)) / h ** 4


# Richardson-extrapolated central differences: step and tolerance per derivative order. The
# truncation error is O(h⁴); rounding is ≈ 1e-16/hⁿ (order 4 with h/2 = 0.04: ≈ 4e-11). Measured
# errors along the paper path: ≤ 1e-12, 5e-11, 2e-10, 3e-9 rad/sⁿ (values are ~1e-2).
STEPS = {1: (1e-3, 1e-11), 2: (1e-2, 1e-9), 3: (4e-2, 2e-9), 4: (8e-2, 2e-8)}


def test_inverse_jet_against_finite_differences_along_paper_path(paper_config):
    """inverse_jet derivatives 1..4 = finite differences of inverse() along the paper path."""
    robot = paper_config.robot
    path = desired_path(paper_config.path, robot)

    def q(t):
        return np.array(inverse(robot.l1, robot.l2, *path.tip(t)[:2], 1.0))

    for t in np.linspace(0.3, 4.7, 12):
        q1_jet, q2_jet = inverse_jet(robot.l1, robot.l2, *path.tip_jet(t), 1.0)
        analytic = np.array([q1_jet, q2_jet]).T
        np.testing.assert_allclose(analytic[0], q(t), rtol=0.0, atol=1e-15)
        for n, (h, tol) in STEPS.items():
            numeric = (4.0 * _central(q, t, n, h / 2.0) - _central(q, t, n, h)) / 3.0
            np.testing.assert_allclose(analytic[n], numeric, rtol=0.0, atol=tol,
                                       err_msg=f'order {n} at t = {t}')


@pytest.fixture(scope='module')
def sympy_inverse():
    """Closed-form IK differentiated 1..4 times by sympy, lambdified once.

    q2 = e·acos((x² + y² − l1² − l2²)/(2·l1·l2)), q1 = atan2(y, x) − atan2(l2·sin q2,
    l1 + l2·cos q2), with x(t), y(t) arbitrary; arguments (l1, l2, e, x jet, y jet).
    """
    t = sp.symbols('t')
    l1, l2, e = sp.symbols('l1 l2 e', real=True)
    x, y = sp.Function('x')(t), sp.Function('y')(t)
    xs = sp.symbols(f'x0:{ORDER + 1}', real=True)
    ys = sp.symbols(f'y0:{ORDER + 1}', real=True)
    q2 = e * sp.acos((x ** 2 + y ** 2 - l1 ** 2 - l2 ** 2) / (2 * l1 * l2))
    q1 = sp.atan2(y, x) - sp.atan2(l2 * sp.sin(q2), l1 + l2 * sp.cos(q2))
    names = {x: xs[0], y: ys[0]}
    for n in range(1, ORDER + 1):
        names.update({sp.diff(x, t, n): xs[n], sp.diff(y, t, n): ys[n]})
    jets = []
    for q in (q1, q2):
        derivatives = [q]
        for _ in range(ORDER):
            derivatives.append(sp.diff(derivatives[-1], t))
        jets.append([d.xreplace(names) for d in derivatives])
    return sp.lambdify((l1, l2, e, xs, ys), jets, 'math')


@pytest.mark.parametrize('elbow', [1.0, -1.0])
def test_inverse_jet_against_sympy(sympy_inverse, elbow):
    """inverse_jet = sympy's derivatives of the closed-form IK, orders 0..4, 1e-10 relative."""
    rng = np.random.default_rng(14 if elbow > 0 else 15)
    for _ in range(200):
        l1, l2, x, y = _random_arm_point(rng)
        x_jet = (x, *rng.uniform(-1.0, 1.0, ORDER))
        y_jet = (y, *rng.uniform(-1.0, 1.0, ORDER))
        expected = np.array(sympy_inverse(l1, l2, elbow, x_jet, y_jet))
        actual = np.array(inverse_jet(l1, l2, x_jet, y_jet, elbow))
        scale = np.maximum(1.0, np.max(np.abs(expected), axis=0))
        assert np.all(np.abs(actual - expected) <= 1e-10 * scale), (l1, l2, x_jet, y_jet)


def test_inverse_jet_on_the_paper_path_against_sympy(sympy_inverse, paper_config):
    """The same sympy reference along the paper path (elbow positive), 1e-10 relative."""
    robot = paper_config.robot
    path = desired_path(paper_config.path, robot)
    for t in np.linspace(0.0, paper_config.path.duration, 26):
        x_jet, y_jet = path.tip_jet(t)
        expected = np.array(sympy_inverse(robot.l1, robot.l2, 1.0, x_jet, y_jet))
        actual = np.array(inverse_jet(robot.l1, robot.l2, x_jet, y_jet, 1.0))
        np.testing.assert_allclose(actual, expected, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize(('l1', 'l2', 'x', 'y', 'shown'), [
    (1.0, 1.0, 3.0, 0.5, '(3, 0.5)'),  # beyond l1 + l2
    (1.0, 0.5, 0.2, -0.1, '(0.2, -0.1)'),  # inside |l1 − l2|
    (1.0, 1.0, 1.5, 1.5, '(1.5, 1.5)'),  # just beyond: r = 2.1213 m
])
def test_out_of_reach_names_the_point(l1, l2, x, y, shown):
    """Out-of-reach points raise KinematicsError naming the point, in inverse and inverse_jet."""
    with pytest.raises(KinematicsError, match=r'out of reach') as error:
        inverse(l1, l2, x, y)
    assert shown in str(error.value)
    with pytest.raises(KinematicsError) as error:
        inverse_jet(l1, l2, (x, 0.1), (y, 0.0))
    assert shown in str(error.value)


def test_stretched_arm_is_singular():
    """At the stretched arm (sin q2 = 0) inverse_jet refuses the derivatives (J is singular)."""
    for phi in (0.0, 0.3, -1.1):
        x, y = 2.0 * math.cos(phi), 2.0 * math.sin(phi)
        with pytest.raises(KinematicsError, match='singular'):
            inverse_jet(1.0, 1.0, (x, 0.1), (y, 0.1))
