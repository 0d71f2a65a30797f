"""The arms' <visual> shapes (fjr_sim.visuals): drawn along the links, changing no dynamics.

References: Pinocchio 4.1's visual geometry model of each URDF (buildGeomFromUrdfString, an
independent URDF parser) and its frame placements: every rod's two ends are its link's origin
and the next joint's (or the tip's) origin, to 1e-12 m at seeded random link angles; the tip
frame carries a sphere. The dynamics with and without the visuals are the same expressions:
fjr's state derivative generates the same C text (so the compile cache keeps its keys too).
"""

import re

import numpy as np
import pinocchio as pin
import pytest
from reference.presets import CONFIG

from fjr_sim import robot as robots
from fjr_sim.arm import numeric_arm
from fjr_sim.compiled import c_source
from fjr_sim.urdf import chain_from_text

VISUAL = re.compile(r'\s*<visual>.*?</visual>', re.DOTALL)


def paper_planar():
    """The URDF fjr writes for config/paper.yaml's planar keys (fjr_sim.robot.planar_urdf)."""
    from fjr_sim.params import load_config

    return robots.planar_urdf(load_config(CONFIG / 'paper.yaml').robot)


CASES = {  # name: (URDF text, tip frame, gravity [m/s²])
    'paper_arm': (lambda: (CONFIG / 'paper_arm.urdf').read_text(), 'tip', (0.0, 0.0, 0.0)),
    'planar3_vertical': (lambda: (CONFIG / 'planar3_vertical.urdf').read_text(), 'tip',
                         (0.0, -9.81, 0.0)),
    'puma560': (lambda: (CONFIG / 'puma560.urdf').read_text(), 'tool0', (0.0, 0.0, -9.81)),
    'paper_planar': (paper_planar, 'tip', (0.0, 0.0, 0.0)),
}


@pytest.fixture(params=sorted(CASES))
def case(request):
    """(URDF text, chain, gravity) of each arm."""
    make, tip, gravity = CASES[request.param]
    text = make()
    return text, chain_from_text(text, tip), gravity


def visual_model(text):
    """Pinocchio's (model, data, geometry model, geometry data) of the URDF's visuals."""
    model = pin.buildModelFromXML(text)
    geometry = pin.buildGeomFromUrdfString(model, text, pin.GeometryType.VISUAL)
    return model, model.createData(), geometry, geometry.createData()


def shapes_of(model, geometry):
    """{frame name: [shape class names]} of the visual geometry."""
    out = {}
    for g in geometry.geometryObjects:
        out.setdefault(model.frames[g.parentFrame].name, []).append(type(g.geometry).__name__)
    return out


def test_every_link_is_drawn_and_the_tip_is_a_sphere(case):
    text, chain, _ = case
    model, _, geometry, _ = visual_model(text)
    shapes = shapes_of(model, geometry)
    assert shapes[chain.base_link] == ['Box']
    for link in chain.links:
        assert shapes[link][0] == 'Cylinder' and set(shapes[link]) == {'Cylinder'}, link
    assert shapes[chain.tip_frame] == ['Sphere']


def test_rods_run_from_their_link_origin_to_the_next_frame(case):
    """Each rod (a cylinder off its frame's origin; housings sit on it) spans its link."""
    text, chain, _ = case
    model, data, geometry, geometry_data = visual_model(text)
    rods = []
    for i, g in enumerate(geometry.geometryObjects):
        frame = model.frames[g.parentFrame]
        offset = (frame.placement.inverse() * g.placement).translation
        if type(g.geometry).__name__ == 'Cylinder' and np.linalg.norm(offset) > 0.0:
            rods.append((i, g.parentFrame, frame.name, g.geometry.halfLength))
    assert {name for _, _, name, _ in rods} >= set(chain.links) - {
        link for link in chain.links if next_origin_is_the_link_origin(text, link)}
    for q in np.random.default_rng(5).uniform(-np.pi, np.pi, size=(5, chain.n)):
        pin.framesForwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, geometry, geometry_data)
        for i, frame, name, half in rods:
            placement = geometry_data.oMg[i]
            ends = [placement.act(np.array([0.0, 0.0, s * half])) for s in (-1.0, 1.0)]
            start = data.oMf[frame].translation
            end = data.oMf[model.getFrameId(next_frame(text, name), pin.BODY)].translation
            np.testing.assert_allclose(ends, [start, end], rtol=0, atol=1e-12)


def next_joint(text, link):
    """(child link, origin xyz) of the joint whose parent is `link` (a serial chain: one)."""
    found = re.findall(rf'<parent link="{link}"/>\s*<child link="(\w+)"/>\s*'
                       r'<origin xyz="([^"]*)"', text)
    assert len(found) == 1, (link, found)
    child, xyz = found[0]
    return child, tuple(float(v) for v in xyz.split())


def next_frame(text, link):
    """The child link of the joint after `link`."""
    return next_joint(text, link)[0]


def next_origin_is_the_link_origin(text, link):
    """Whether the joint after `link` sits at its origin (nothing to draw a rod along)."""
    return not any(next_joint(text, link)[1])


def test_visuals_change_no_dynamics(case):
    """The state derivative with and without the visuals: the same generated C text."""
    text, chain, gravity = case
    stripped = VISUAL.sub('', text)
    assert '<visual>' in text and '<visual>' not in stripped
    bare = chain_from_text(stripped, chain.tip_frame)
    derivative = [c_source(numeric_arm(c, gravity)._f['derivative']) for c in (chain, bare)]
    assert derivative[0] == derivative[1]
