"""The plant's RK4 integration: 4th-order convergence, and negligible against what the DLCC uses.

References: scipy's DOP853 at rtol = 1e-13 (convergence), and step halving ×8 (the trial
results with plant.substeps = 8 against the default 1).
"""

from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from fjr_controller.trial import run_trial
from fjr_sim.dynamics import ArmModel
from fjr_sim.integrate import advance

X0 = (0.3, 1.2, 0.6, 0.8, 0.5, -1.0, 0.0, 1.0)  # springs loaded, moving [rad, rad/s]
TAU = (0.3, -0.2)  # held [N·m]


def test_rk4_is_fourth_order(paper_config):
    """Error against DOP853 over 0.2 s falls ×16 per halving of h (accepted 14 … 18).

    Measured with h = 5, 2.5, 1.25 ms: errors 7.2e-8, 4.7e-9, 3.0e-10, ratios 15.3 and 15.7; the
    reference's own error (~1e-13) is far below.
    """
    model = ArmModel(paper_config.robot, 1.0)
    duration = 0.2
    reference = solve_ivp(lambda t, y: model.derivative(y, *TAU), (0.0, duration), X0,
                          method='DOP853', rtol=1e-13, atol=1e-14).y[:, -1]
    errors = [float(np.max(np.abs(np.array(advance(model, X0, *TAU, duration, n)) - reference)))
              for n in (40, 80, 160)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(14.0 < r < 18.0 for r in ratios), (errors, ratios)


@pytest.mark.parametrize('method', ['link_fl', 'feedforward'])
def test_substeps_do_not_change_the_dlcc_quantities(paper_config, method):
    """Max tip error and max utilization with 8 RK4 substeps equal those with 1 to 1e-9.

    Payload 1 kg, 1 kHz. Measured differences (substeps 8 vs 1): link_fl 4.4e-16 m and 6.0e-12,
    feedforward 3.1e-15 m and 8.7e-14; states differ by ≤ 6.3e-13. The DLCC compares these
    quantities with R_p = 7.9 mm and 1, so the default integration is more than accurate enough.
    """
    results = {}
    for substeps in (1, 8):
        config = replace(paper_config, controller=replace(paper_config.controller, method=method),
                         plant=replace(paper_config.plant, substeps=substeps))
        trial = run_trial(config, 1.0)
        assert trial.complete and not trial.diverged
        s = trial.summary()
        results[substeps] = (s['max_tip_error_m'], s['max_utilization'], trial.state)
    (e1, u1, x1), (e8, u8, x8) = results[1], results[8]
    assert abs(e8 - e1) < 1e-9, (e1, e8)
    assert abs(u8 - u1) < 1e-9, (u1, u8)
    # The runs are not identical copies: substeps really changed the integration.
    assert 0.0 < float(np.max(np.abs(x8 - x1))) < 1e-9
