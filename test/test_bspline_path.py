"""B-spline basis and the bspline path type (path.type: bspline).

References: scipy.interpolate.BSpline (another implementation of the same splines, not used by
fjr), a polynomial written in the spline space by least squares (it must come back exactly),
and the time scaling of a path done by hand.
"""

from dataclasses import replace
import math

from conftest import PAPER_YAML
import numpy as np
import pytest
from scipy.interpolate import BSpline

from fjr_dlcc.tradeoffs import with_duration
from fjr_sim import bspline
from fjr_sim.params import ConfigError, load_config
from fjr_sim.params_yaml import dump_yaml
from fjr_sim.path import BSplinePath
from fjr_sim.reference import desired_path


@pytest.mark.parametrize('degree', [5, 6, 9])
@pytest.mark.parametrize('uniform', [True, False])
def test_basis_matches_scipy(degree, uniform):
    """Jets up to the 4th derivative equal scipy's BSpline to 1e-12 of their size."""
    rng = np.random.default_rng(degree)
    if uniform:
        knots = bspline.clamped_knots(8.0, 13, degree)
    else:
        inner = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 8.0, 12)), [8.0]])
        knots = np.concatenate([np.zeros(degree), inner, np.full(degree, 8.0)])
    count = len(knots) - degree - 1
    c = rng.normal(size=(3, count))
    t = np.concatenate([[0.0, 8.0], rng.uniform(0.0, 8.0, 300), knots[degree:-degree]])
    jets = bspline.evaluate(knots, degree, c, t, 4)
    reference = BSpline(knots, c.T, degree)
    for order in range(5):
        expected = reference(t, nu=order).T
        assert np.max(np.abs(jets[order] - expected)) <= 1e-12 * np.max(np.abs(expected))


def test_clamped_knots_end_exactly():
    """The last knot is the duration itself (the last sample must land on it)."""
    for duration in (0.3, 7.77, 8.0):
        knots = bspline.clamped_knots(duration, 7, 9)
        assert knots[-1] == duration and knots[0] == 0.0 and len(knots) == 7 + 1 + 2 * 9


def _bspline_params(knots, coefficients, duration=2.0):
    return {'type': 'bspline', 'duration': duration, 'x': [], 'y': [],
            'knots': [float(k) for k in knots],
            'q': {f'joint{i + 1}': [float(v) for v in c] for i, c in enumerate(coefficients)}}


@pytest.fixture
def params(tmp_path):
    """A writer of an overlay of config/paper.yaml with the given path section."""

    def write(path):
        file = tmp_path / 'overlay.yaml'
        file.write_text(dump_yaml({'/**': {'ros__parameters': {'path': path}}}))
        return load_config(PAPER_YAML, file)

    return write


def test_a_polynomial_in_the_spline_space_comes_back(params):
    """q(t) = a + b·t³ written as a degree-5 spline (least squares) is evaluated exactly."""
    knots = bspline.clamped_knots(2.0, 4, 5)
    t = np.linspace(0.0, 2.0, 40)
    k, B = bspline.basis(knots, 5, t, 0)
    A = np.zeros((len(t), len(knots) - 6))
    np.put_along_axis(A, (k - 5)[:, None] + np.arange(6), B[0], axis=1)
    q = np.array([0.1 + 0.2 * t ** 3, -0.3 * t ** 3 + 1.0])
    c = np.linalg.lstsq(A, q.T, rcond=None)[0].T
    config = params(_bspline_params(knots, c))
    path = desired_path(config.path, config.robot)
    assert isinstance(path, BSplinePath)
    s = np.array([0.0, 0.7, 1.3, 2.0])
    jets = path.jets(s)
    assert np.allclose(jets[0], [0.1 + 0.2 * s ** 3, -0.3 * s ** 3 + 1.0], atol=1e-12)
    assert np.allclose(jets[3], [1.2 + 0 * s, -1.8 + 0 * s], atol=1e-10)
    assert np.allclose(jets[4], 0.0, atol=1e-9)


def test_time_scaled_bspline_path(params):
    """with_duration scales the knots: q_T(t) = q_T0(t·T0/T), derivatives by (T0/T)^k."""
    rng = np.random.default_rng(3)
    knots = bspline.clamped_knots(2.0, 6, 5)
    config = params(_bspline_params(knots, rng.normal(size=(2, len(knots) - 6))))
    scaled = with_duration(config, 5.0)
    assert scaled.path.duration == 5.0 and scaled.path.knots[-1] == pytest.approx(5.0)
    t = np.linspace(0.0, 5.0, 11)
    a = desired_path(scaled.path, scaled.robot).jets(t)
    b = desired_path(config.path, config.robot).jets(t * 2.0 / 5.0)
    for order in range(5):
        assert np.allclose(a[order], b[order] * (2.0 / 5.0) ** order, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize(('change', 'message'), [
    ({'knots': [0.0] * 5 + [2.0] * 5}, r'path\.knots has 10 values .* degree 0, below 5'),
    ({'knots': [0.0] * 7 + [1.0] + [1.5] * 7}, r'path\.knots span \[0, 1\.5\] s.*\[0, 2\] s'),
    ({'knots': [0.0] * 7 + [1.5, 1.0] + [2.0] * 6}, r'path\.knots must be non-decreasing'),
    ({'knots': [0.0] * 7 + [math.nan] + [2.0] * 7}, r'path\.knots\[7\] must be finite'),
    ({'q': {'joint1': [0.0] * 9, 'joint2': [0.0] * 8}}, r'path\.q: every joint .* \[8, 9\]'),
    ({'q': {}}, r'path\.q is needed for path\.type = bspline'),
    ({'x': [1.0]}, r'path\.x is for path\.type = cartesian \(this path is bspline\)'),
])
def test_bad_bspline_is_refused_naming_its_key(params, change, message):
    """A bspline path that cannot be evaluated is refused before any work, naming the key."""
    path = _bspline_params([0.0] * 7 + [1.0] + [2.0] * 7, np.zeros((2, 9)))
    path.update(change)
    with pytest.raises(ConfigError, match=message):
        params(path)


def test_knots_on_another_path_type_are_refused(paper_config):
    """path.knots is only for bspline paths."""
    with pytest.raises(ConfigError, match=r'path\.knots is for path\.type = bspline'):
        replace(paper_config.path, knots=(0.0, 1.0))
