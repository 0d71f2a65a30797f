"""Desired path: the paper's polynomials, the joint reference, and refusal of bad paths.

References: the paper's path written here (x_d = 1.05 − 0.02·t², y_d = 1.05 + 0.01·t²), forward
kinematics, central finite differences, and an independent scan of the samples with the law of
cosines (cos q2 = (r² − l1² − l2²)/(2·l1·l2)) for where a path must be refused.
"""

from dataclasses import replace
import math

from conftest import REPO
import numpy as np
import pytest

from fjr_sim import clock
from fjr_sim import robot as robots
from fjr_sim.clock import sample_count, sample_time
from fjr_sim.kinematics import forward, inverse_jet
from fjr_sim.params import ConfigError, load_config
from fjr_sim.path import PathError
from fjr_sim.reference import CachedReference, desired_path

PERIOD_NS = 1_000_000


@pytest.fixture
def paper_path(paper_config):
    """desired_path of config/paper.yaml."""
    return desired_path(paper_config.path, paper_config.robot)


def test_paper_path_tip_and_jets(paper_path):
    """tip_jet = the paper's polynomials and their derivatives, to 1e-15 m."""
    for t in np.linspace(0.0, 5.0, 11):
        x_jet, y_jet = paper_path.tip_jet(t)
        assert x_jet == pytest.approx((1.05 - 0.02 * t * t, -0.04 * t, -0.04, 0.0, 0.0), abs=1e-15)
        assert y_jet == pytest.approx((1.05 + 0.01 * t * t, 0.02 * t, 0.02, 0.0, 0.0), abs=1e-15)
        assert paper_path.tip(t) == (x_jet[0], y_jet[0], 0.0)
    assert paper_path.tip(5.0) == pytest.approx((0.55, 1.30, 0.0), abs=1e-15)


def test_paper_path_is_valid_and_reference_reaches_the_tip(paper_config, paper_path):
    """The paper path validates; forward(q_d) = tip to 1e-13 m, with q2 > 0 (elbow positive)."""
    paper_path.validate(paper_config.controller.period_ns)
    robot = paper_config.robot
    for t in np.linspace(0.0, 5.0, 51):
        r = paper_path.reference(t)
        assert r.q[1] > 0.0
        assert forward(robot.l1, robot.l2, *r.q) == pytest.approx(paper_path.tip(t)[:2], abs=1e-13)


def test_negative_elbow(paper_config):
    """elbow: negative gives q2 < 0 and still reaches the tip (1e-13 m)."""
    path = desired_path(replace(paper_config.path, elbow='negative'), paper_config.robot)
    robot = paper_config.robot
    for t in (0.0, 2.5, 5.0):
        r = path.reference(t)
        assert r.q[1] < 0.0
        assert forward(robot.l1, robot.l2, *r.q) == pytest.approx(path.tip(t)[:2], abs=1e-13)


def test_reference_derivatives_against_finite_differences(paper_path):
    """Each derivative of reference() = central difference of the one below (h = 1e-4 s).

    Truncation h²/6·|next-but-one derivative| ≲ 2e-10, rounding ≈ 1e-16/h = 1e-12: tolerance
    1e-9 rad/sⁿ (the derivatives themselves are 1e-3 … 1e-1).
    """
    h = 1e-4
    for t in np.linspace(0.1, 4.9, 25):
        r, before, after = (paper_path.reference(s) for s in (t, t - h, t + h))
        for lower, upper in (('q', 'dq'), ('dq', 'ddq'), ('ddq', 'd3q'), ('d3q', 'd4q')):
            numeric = (np.subtract(getattr(after, lower), getattr(before, lower))) / (2 * h)
            np.testing.assert_allclose(getattr(r, upper), numeric, rtol=0.0, atol=1e-9,
                                       err_msg=f'{upper} at t = {t}')


def _first_bad_sample(spec, robot, margin):
    """(t, x, y) of the first sample out of reach or with |sin q2| < margin, by the cosine law."""
    path = desired_path(spec, robot)
    for k in range(sample_count(spec.duration, PERIOD_NS) + 1):
        t = sample_time(k, PERIOD_NS)
        x, y, _ = path.tip(t)
        cos_q2 = (x * x + y * y - robot.l1 ** 2 - robot.l2 ** 2) / (2.0 * robot.l1 * robot.l2)
        if abs(cos_q2) > 1.0 or math.sqrt(1.0 - cos_q2 * cos_q2) < margin:
            return t, x, y
    return None


def _names_time_and_point(message, t, x, y):
    return f't = {t:.6g} s' in message and f'({x:.6g}, {y:.6g})' in message


def test_path_leaving_the_workspace_is_refused(paper_config):
    """x_d = 1.05 + 0.3·t² (y_d the paper's) leaves reach (r = 2 m) at t ≈ 1.4593 s.

    With no singularity margin it is refused as out of reach at the first sample beyond, naming
    that time and point.
    """
    spec = replace(paper_config.path, x=(1.05, 0.0, 0.3), singularity_margin=0.0)
    expected = _first_bad_sample(spec, paper_config.robot, 0.0)
    assert expected is not None and expected[0] == 1.46
    with pytest.raises(PathError, match='out of reach') as error:
        desired_path(spec, paper_config.robot).validate(PERIOD_NS)
    assert _names_time_and_point(str(error.value), *expected), str(error.value)


def test_path_starting_out_of_reach_is_refused(paper_config):
    """A path that starts beyond reach (x_d(0) = 3 m) is refused at t = 0, naming the point."""
    spec = replace(paper_config.path, x=(3.0, -0.1), y=(0.0,))
    with pytest.raises(PathError, match='out of reach') as error:
        desired_path(spec, paper_config.robot).validate(PERIOD_NS)
    assert _names_time_and_point(str(error.value), 0.0, 3.0, 0.0), str(error.value)


@pytest.mark.parametrize(('x', 'y', 'duration'), [
    ((1.05, 0.0, 0.3), (1.05,), 5.0),  # the paper path's start, then straight out of reach
    ((1.9, 0.05), (0.0,), 2.0),  # towards the fully stretched arm, reaching it at t = 2 s
    ((1.5, 0.5), (0.0,), 2.0),  # through the fully stretched arm at t = 1 s
    ((0.5, -0.5), (0.02,), 1.5),  # past the base: folds towards q2 = π
])
def test_path_near_the_singularity_is_refused(paper_config, x, y, duration):
    """A path within singularity_margin of sin q2 = 0 is refused, naming the time and point.

    The first such sample is found here independently by the cosine law.
    """
    spec = replace(paper_config.path, x=x, y=y, duration=duration)
    expected = _first_bad_sample(spec, paper_config.robot, spec.singularity_margin)
    assert expected is not None
    with pytest.raises(PathError, match='singularity') as error:
        desired_path(spec, paper_config.robot).validate(PERIOD_NS)
    assert _names_time_and_point(str(error.value), *expected), str(error.value)


def test_path_starting_on_the_stretched_arm_names_the_point(paper_config):
    """A path that starts on the stretched arm (2, 0) m is refused at t = 0, naming the point."""
    spec = replace(paper_config.path, x=(2.0, -0.05), y=(0.0,), duration=2.0)
    with pytest.raises(PathError) as error:
        desired_path(spec, paper_config.robot).validate(PERIOD_NS)
    assert _names_time_and_point(str(error.value), 0.0, 2.0, 0.0), str(error.value)


def test_joint_path_reference_is_its_polynomials_and_derivatives(paper_config):
    """path.type = joint: q_d,i(t) and its 4 derivatives, by hand, to 1e-13 (Horner at t = 5 s)."""
    spec = replace(paper_config.path, type='joint', x=(), y=(),
                   q={'joint2': (1.0, 0.0, 0.5, 0.1), 'joint1': (0.2, -0.3, 0.0, 0.0, 0.01)})
    path = desired_path(spec, paper_config.robot)
    path.validate(PERIOD_NS)
    for t in np.linspace(0.0, 5.0, 11):
        r = path.reference(t)
        q1 = (0.2 - 0.3 * t + 0.01 * t ** 4, -0.3 + 0.04 * t ** 3, 0.12 * t ** 2, 0.24 * t, 0.24)
        q2 = (1.0 + 0.5 * t ** 2 + 0.1 * t ** 3, t + 0.3 * t ** 2, 1.0 + 0.6 * t, 0.6, 0.0)
        assert np.array(r) == pytest.approx(np.column_stack((q1, q2)), abs=1e-13)


def test_joint_path_naming_other_joints_is_refused(paper_config):
    """path.q must give one polynomial per joint of the arm, by name."""
    spec = replace(paper_config.path, type='joint', x=(), y=(), q={'joint1': (0.0,)})
    with pytest.raises(ConfigError, match=r"path.q names joint1; the arm's joints are joint1, "
                                          r'joint2'):
        desired_path(spec, paper_config.robot)


@pytest.mark.parametrize('preset', ['paper.yaml', 'puma560.yaml'])
def test_the_reference_built_in_blocks_is_the_sample_by_sample_one(preset, monkeypatch):
    """CachedReference in blocks of 7 samples = a plain loop over the 51 samples of 0.05 s.

    Reference: for each sample k, t = sample_time(k) with Python integers, and the jets of
    inverse_jet (cartesian) or Horner (joint) on that one time; tips by the path's tip or the
    arm's forward kinematics. Times exact; jets and tips to 1e-14 relative (the same numpy
    functions on one number and on a block: bit for bit on this machine).
    """
    monkeypatch.setattr(clock, 'BLOCK', 7)
    config = load_config(REPO / 'config' / preset)
    spec = replace(config.path, duration=0.05)
    path = desired_path(spec, config.robot)
    period = config.controller.period_ns
    reference = CachedReference(path, config.robot, period)
    count = sample_count(spec.duration, period) + 1
    assert count == 51 and reference.R.shape[1] == count
    times = [sample_time(k, period) for k in range(count)]
    assert reference.times.tolist() == times
    if spec.type == 'cartesian':
        jets = [np.array(inverse_jet(path.l1, path.l2, *path.tip_jet(t), path.elbow)).T
                for t in times]
        tips = [path.tip(t) for t in times]
    else:
        coefficients = spec.joint_coefficients(robots.robot_chain(config.robot).joints)
        jets = [np.array([[np.polynomial.polynomial.polyval(t, np.polynomial.polynomial.polyder(
            c, k)) if k < len(c) else 0.0 for c in coefficients] for k in range(5)])
            for t in times]
        tips = [robots.numeric(config.robot).tip(j[0]) for j in jets]
    expected = np.column_stack([j.reshape(-1) for j in jets])
    np.testing.assert_allclose(reference.R, expected, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(reference.tips, np.array(tips, dtype=float).reshape(count, 3),
                               rtol=1e-14, atol=1e-15)
    k = 17
    assert reference.column(times[k]) is not None
    np.testing.assert_array_equal(reference.column(times[k]), reference.R[:, k])
    between = 0.5 * (times[k] + times[k + 1])
    np.testing.assert_array_equal(reference.column(between),
                                  np.concatenate(path.reference(between)))


def test_a_jet_that_overflows_is_refused_at_its_sample(paper_config):
    """x_d = 1.05 + 1e307·t⁴: at t = 0 the point is the paper's, but x⁗ = 2.4e308 overflows.

    Refused at t = 0 as not finite (cartesian and joint paths alike).
    """
    spec = replace(paper_config.path, x=(1.05, 0.0, 0.0, 0.0, 1e307))
    with pytest.raises(PathError, match=r'the joint reference of the desired path at t = 0 s '
                                        r'is not finite'):
        desired_path(spec, paper_config.robot).validate(PERIOD_NS)
    joint = replace(paper_config.path, type='joint', x=(), y=(),
                    q={'joint1': (0.0, 0.0, 0.0, 0.0, 1e307), 'joint2': (1.0,)})
    with pytest.raises(PathError, match=r'desired joint path at t = 0 s is not finite'):
        desired_path(joint, paper_config.robot).validate(PERIOD_NS)
