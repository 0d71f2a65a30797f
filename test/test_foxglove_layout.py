"""config/foxglove_layout.json: valid layout JSON that names only topics fjr publishes or records.

References: the topic names of fjr's contract (fjr_sim.topics, what the nodes publish live) and
of its recordings (fjr_dlcc.trial_bag.TOPICS); config/paper.yaml for the base link, R_p and
the motor constants the user scripts use; tools/make_foxglove_layout.py, which must reproduce
the file byte for byte.
"""

import importlib.util
import json
from pathlib import Path
import re

import pytest

from fjr_dlcc.trial_bag import TOPICS as RECORDED
from fjr_sim import topics
from fjr_sim.params import load_config

REPO = Path(__file__).resolve().parent.parent
LAYOUT = REPO / 'config' / 'foxglove_layout.json'
LIVE = {value for name, value in vars(topics).items() if name.endswith('_TOPIC')}
SCRIPT_EXPORT = re.compile(r'export const (inputs|output) = (.*);')


@pytest.fixture(scope='module')
def layout():
    """The layout file, parsed."""
    return json.loads(LAYOUT.read_text(encoding='utf-8'))


def generator():
    """tools/make_foxglove_layout.py as a module (tools/ is not a package)."""
    spec = importlib.util.spec_from_file_location('make_foxglove_layout',
                                                  REPO / 'tools' / 'make_foxglove_layout.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def panel_ids(node):
    """The panel ids of a layout's mosaic tree (leaves are ids, branches first/second)."""
    if isinstance(node, str):
        return [node]
    assert node['direction'] in ('row', 'column') and 0 < node['splitPercentage'] < 100
    return panel_ids(node['first']) + panel_ids(node['second'])


def scripts(layout):
    """{script id: (inputs, output)} of the layout's user scripts."""
    out = {}
    for key, script in layout['userNodes'].items():
        exports = dict(SCRIPT_EXPORT.findall(script['sourceCode']))
        out[key] = (json.loads(exports['inputs']), json.loads(exports['output']))
    return out


def topic_of(path):
    """The topic of a Foxglove message path ('/a/b.field[0]' -> '/a/b')."""
    return path.split('.', 1)[0]


def test_the_generator_reproduces_the_layout_byte_for_byte():
    assert generator().text() == LAYOUT.read_text(encoding='utf-8')


def test_the_layout_is_foxgloves_json_with_every_panel_configured(layout):
    assert set(layout) == {'configById', 'globalVariables', 'userNodes', 'playbackConfig',
                           'layout'}
    ids = panel_ids(layout['layout'])
    assert sorted(ids) == sorted(layout['configById'])
    assert {i.split('!')[0] for i in ids} == {'3D', 'Plot'}


def test_the_3d_panel_shows_the_arm_and_markers_in_the_base_link(layout, paper_config):
    from fjr_sim import robot as robots

    base = robots.robot_chain(paper_config.robot).base_link
    (three_d,) = [c for i, c in layout['configById'].items() if i.startswith('3D!')]
    assert three_d['followTf'] == base == three_d['layers']['grid']['frameId']
    assert set(three_d['topics']) == {topics.ROBOT_DESCRIPTION_TOPIC, topics.PATH_MARKERS_TOPIC,
                                      topics.TIP_MARKERS_TOPIC}
    assert all(t['visible'] for t in three_d['topics'].values())


def test_every_topic_is_one_fjr_publishes_or_records(layout):
    """3D topics, plotted paths and script inputs: fjr's (live or recorded) or a script's."""
    outputs = {output for _, output in scripts(layout).values()}
    assert all(o.startswith('/studio_script/') for o in outputs)
    used = {topic for inputs, _ in scripts(layout).values() for topic in inputs}
    for config in layout['configById'].values():
        used |= set(config.get('topics', {}))
        used |= {topic_of(p['value']) for p in config.get('paths', ())}
    known = LIVE | set(RECORDED)
    assert used - outputs <= known, used - outputs - known
    assert outputs <= used, 'a script whose output no panel shows'
    assert {'/fjr/tip', '/fjr/tip_desired'} <= used and '/fjr/tip' in RECORDED


def test_the_scripts_carry_the_studys_r_p_and_motor_band(layout):
    config = load_config(REPO / 'config' / 'paper.yaml')
    sources = {k: s['sourceCode'] for k, s in layout['userNodes'].items()}
    assert f'const R_P = {config.study.r_p!r};' in sources['fjr_tip_error']
    band = sources['fjr_torque_band']
    assert f'const TAU_STALL = [{config.motor.tau_stall!r}, {config.motor.tau_stall!r}];' in band
    assert f'const W_NOLOAD = [{config.motor.w_noload!r}, {config.motor.w_noload!r}];' in band
    assert 'const ROTORS = ["joint1_rotor", "joint2_rotor"];' in band
