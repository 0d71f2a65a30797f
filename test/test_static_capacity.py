"""The static limit (fjr_dlcc.static_capacity) against the Robotics Toolbox and the plant at rest.

References: roboticstoolbox-python 1.5's Robot.payload_capacity (its own URDF reader, RNE
gravity load and geometric Jacobian; a test-only dependency, pinned in requirements.txt): per
pose and joint the multiple of the payload's wrench that reaches the stall torque after the
arm's own gravity load, with the wrench of 1 kg at the centre of mass (force m·g at the tip
frame and its moment (R·c) × m·g), relative 1e-9 (the worst seen is 4.4e-13); and the elastic
plant's own derivative: at the binding pose with the static capacity on board, the state
θ = q + g/K at rest is an equilibrium (ẋ = 0 to 1e-12) under τ = g(q) with the binding joint
at its stall torque.
"""

from dataclasses import replace

from conftest import REPO
import numpy as np
import pytest
from roboticstoolbox.models.URDF.URDFRobot import URDF_file
from roboticstoolbox.robot.Robot import Robot

from fjr_dlcc.static_capacity import pose_limits, static_capacity
from fjr_dlcc.study import run_and_report
from fjr_sim import robot as robots
from fjr_sim.params import joint_values, load_config
from fjr_sim.reference import path_reference

COM = (0.1, -0.04, 0.12)  # [m] in the tip frame
RADII = (0.05, 0.04, 0.03)  # [m]: no part in a static load, given to show it
EVERY = 25  # RTB is slow per pose: every 25th control sample of the path


def preset(name, com=COM):
    config = load_config(REPO / 'config' / f'{name}.yaml')
    return replace(config, robot=replace(config.robot, payload_com=com, payload_gyration=RADII))


def toolbox_limits(robot, motor, qs):
    """RTB's payload_capacity at each pose, for 1 kg at the centre of mass [kg] (k × n)."""
    links, name, _ = URDF_file(robot.urdf)
    rtb = Robot(links, name=name)
    rtb.gravity = np.asarray(robot.gravity)
    n = qs.shape[1]
    stall = np.asarray(joint_values('motor.tau_stall', motor.tau_stall, n))
    g = np.asarray(robot.gravity)
    out = []
    for q in qs:
        R = rtb.fkine(q, end=robot.tip_frame).R
        wrench = np.concatenate([g, np.cross(R @ np.asarray(robot.payload_com), g)])
        out.append(rtb.payload_capacity(q[None], stall, wrench)[0])
    return np.array(out)


@pytest.mark.parametrize('name', ['planar3_vertical', 'puma560'])
def test_static_capacity_against_the_robotics_toolbox(name):
    """Per pose and joint, and the capacity with its joint and time, along the desired path."""
    config = preset(name)
    robot = config.robot
    reference = path_reference(config.path, robot, config.controller.period_ns)
    n = robots.joint_count(robot)
    qs = reference.R[:n].T
    mine = pose_limits(robot, config.motor, qs)
    theirs = toolbox_limits(robot, config.motor, qs[::EVERY])
    sampled = mine[::EVERY]
    assert np.array_equal(np.isfinite(sampled), np.isfinite(theirs))
    finite = np.isfinite(theirs)
    assert np.all(np.abs(sampled[finite] - theirs[finite]) <= 1e-9 * np.abs(theirs[finite]))
    found = static_capacity(config)
    k, i = np.unravel_index(int(np.argmin(mine)), mine.shape)
    assert (found.kg, found.joint, found.time_s) == (mine[k, i], i + 1, reference.times[k])
    if k % EVERY == 0:
        assert abs(found.kg - np.min(theirs)) <= 1e-9 * found.kg


@pytest.mark.parametrize('name', ['planar3_vertical', 'puma560'])
def test_the_elastic_arm_holds_its_static_capacity_at_rest(name):
    """At the binding pose with the capacity on board: θ = q + g/K at rest is an equilibrium.

    τ = K·(θ − q) = g(q) holds it (ẋ = 0), and the binding joint's torque is its stall torque:
    the spring's deflection changes where the rotor stands, not the torque.
    """
    config = preset(name)
    robot = config.robot
    found = static_capacity(config)
    reference = path_reference(config.path, robot, config.controller.period_ns)
    n = robots.joint_count(robot)
    q = reference.R[:n, round(found.time_s * 1e9 / config.controller.period_ns)]
    p = robots.parameters(robot, found.kg)
    arm = robots.numeric(robot)
    g = arm.gravity(q, p)
    K = np.asarray(joint_values('robot.K', robot.K, n))
    x = np.concatenate([q, q + g / K, np.zeros(2 * n)])
    assert np.max(np.abs(arm.derivative(x, g, p))) < 1e-12
    stall = np.asarray(joint_values('motor.tau_stall', config.motor.tau_stall, n))
    i = found.joint - 1
    assert abs(abs(g[i]) - stall[i]) <= 1e-12 * stall[i]
    assert np.all(np.abs(g) <= stall * (1.0 + 1e-12))


def test_an_arm_too_weak_for_itself_holds_nothing():
    """Stall torques below the arm's own gravity load: 0 kg, naming the joint (RTB: nan)."""
    config = preset('planar3_vertical')
    config = replace(config, motor=replace(config.motor, tau_stall=(60.0, 60.0, 0.5)))
    found = static_capacity(config)
    assert found.kg == 0.0 and found.joint == 3 and found.time_s == 0.0


def test_summary_and_report_state_the_static_limit(tmp_path, paper_config):
    """summary.json's static_capacity and the report's share of it the motion costs.

    The paper's arm moves in a horizontal plane: no static limit (null). The vertical arm on a
    0.5 s path: the figure of static_capacity, and 1 − DLCC/static in the report.
    """
    short = replace(paper_config, path=replace(paper_config.path, duration=0.2),
                    study=replace(paper_config.study, methods=('link_fl',), max_payload=1.0))
    summary = run_and_report(short, tmp_path / 'paper', show_progress=False)
    assert summary['static_capacity'] == {'kg': None, 'joint': None, 'time_s': None}
    assert 'Static capacity: unbounded' in (tmp_path / 'paper' / 'report.md').read_text()
    config = preset('planar3_vertical')
    config = replace(config, path=replace(config.path, duration=0.5),
                     study=replace(config.study, methods=('link_fl',), max_payload=8.0))
    summary = run_and_report(config, tmp_path / 'planar3', show_progress=False)
    found = static_capacity(config)
    assert summary['static_capacity'] == {'kg': found.kg, 'joint': found.joint,
                                          'time_s': found.time_s}
    dlcc = summary['controllers']['link_fl']['search']['dlcc_kg']
    report = (tmp_path / 'planar3' / 'report.md').read_text()
    assert f'Static capacity: {found.kg:.3f} kg (joint {found.joint}' in report
    assert f'{100.0 * (1.0 - dlcc / found.kg):.1f} %' in report
