"""Inputs that ask for unbounded work are refused before any work, naming the key and the bound.

Each case reproduces one found on the previous release: a 1e-300 kg tolerance (bisected until
the disk filled), a 1e6 s path and 1 MHz for 1000 s (hours validating 1e9 samples), --workers
10000 (a hang), /dev/zero as the URDF or the config (read whole), and `1.0e12` in a config
(refused as "not a number": PyYAML's YAML 1.1 floats), a JointState naming a joint twice (the
first taken silently) and 20,000 joint-name orders (the controller's cache grew by 140 MB).
Reference for the numbers: Python's float() of the same text and rclpy's reading of the same
params file (rcl_yaml_param_parser).
Every refusal is timed: it must return within FAST_S, a generous bound for a loaded machine
(measured here: a few milliseconds each).
"""

from dataclasses import replace
import os
import time
import tracemalloc

from conftest import PAPER_YAML, REPO
import numpy as np
import pytest
import yaml

from fjr_dlcc import cli, parallel
from fjr_sim import robot as robots
from fjr_sim.limits import MAX_CONFIG_BYTES, MAX_URDF_BYTES
from fjr_sim.params import ConfigError, load_config
from fjr_sim.params_yaml import dump_yaml, load_yaml
from fjr_sim.reference import CachedReference, desired_path, path_reference
from fjr_sim.state import ORDERS_KEPT, JointNameError, JointOrders, joint_indices
from fjr_sim.urdf import UrdfError, load_chain

FAST_S = 1.0  # longest a refusal may take [s]
JOINT_PATH_YAML = REPO / 'config' / 'planar3_vertical.yaml'


class Timer:
    """Wall time of a `with` block [s], in `elapsed`."""

    def __enter__(self):
        self.start = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.elapsed = time.perf_counter() - self.start


def overlay(tmp_path, text, name='overlay.yaml'):
    """A params file of `text`, the `ros__parameters` block (YAML, indented by 4)."""
    path = tmp_path / name
    body = ''.join(f'    {line}\n' for line in text.strip().splitlines())
    path.write_text(f'/**:\n  ros__parameters:\n{body}')
    return path


def refused(error_type, call, *parts):
    """Run call(), expecting error_type within FAST_S whose message holds every one of `parts`."""
    with Timer() as timer, pytest.raises(error_type) as error:
        call()
    message = str(error.value)
    assert all(part in message for part in parts), message
    assert timer.elapsed < FAST_S, f'{timer.elapsed:.3f} s: {message}'
    return message


# -- the payload search ---------------------------------------------------------------------------

def test_a_tolerance_of_1e_300_is_refused_naming_the_bound(tmp_path):
    """study.tolerance: 1e-300 (bisected forever before) names the key, value and 1e-6 kg."""
    path = overlay(tmp_path, 'study: {tolerance: 1.0e-300}')
    refused(ConfigError, lambda: load_config(PAPER_YAML, path), 'study.tolerance = 1e-300',
            '[1e-06, inf]')


def test_a_tolerance_finer_than_the_payloads_float_spacing_is_refused(tmp_path):
    """At max_payload 1e12 kg doubles are 1.2e-4 kg apart: a 1 g tolerance cannot be bisected.

    Bound: 1024·math.ulp(1e12) = 1024·2⁻¹³ = 0.125 kg; 0.125 kg itself is accepted.
    """
    path = overlay(tmp_path, 'study: {tolerance: 0.001, payload_step: 1.0e9, '
                             'max_payload: 1.0e12}')
    refused(ConfigError, lambda: load_config(PAPER_YAML, path), 'study.tolerance = 0.001 kg',
            'below 0.125 kg', 'study.max_payload = 1e+12 kg')
    accepted = overlay(tmp_path, 'study: {tolerance: 0.125, payload_step: 1.0e9, '
                                 'max_payload: 1.0e12}', 'accepted.yaml')
    assert load_config(PAPER_YAML, accepted).study.tolerance == 0.125


def test_more_than_ten_thousand_payload_steps_are_refused(tmp_path):
    """20 kg in 1e-3 kg steps is 2·10⁴ trials before the first failure: refused, bound named."""
    path = overlay(tmp_path, 'study: {tolerance: 1.0e-6, payload_step: 1.0e-3}')
    refused(ConfigError, lambda: load_config(PAPER_YAML, path), '2e+04 payload steps',
            'more than 10000', 'study.payload_step')


# -- trial length ---------------------------------------------------------------------------------

def test_a_joint_path_of_1e6_seconds_is_refused_before_any_work(tmp_path):
    """1e6 s at 1 kHz is 1e9 samples: refused naming path.max_samples and 10⁷."""
    path = overlay(tmp_path, 'path: {duration: 1.0e6}')
    refused(ConfigError, lambda: load_config(JOINT_PATH_YAML, path), 'path.duration = 1e+06 s',
            '1e+09 control samples', 'path.max_samples = 10000000')


def test_one_megahertz_for_1000_seconds_is_refused_before_any_work(tmp_path):
    """controller.rate_hz 1e6 for 1000 s is 1e9 samples: refused naming the rate and bound."""
    path = overlay(tmp_path, 'path: {duration: 1000.0}\ncontroller: {rate_hz: 1.0e6}')
    refused(ConfigError, lambda: load_config(PAPER_YAML, path), 'controller.rate_hz = 1e+06 Hz',
            'path.max_samples = 10000000')


def test_the_nodes_reference_refuses_a_long_path_before_building_it(paper_config):
    """The nodes build sections, not a Config: path_reference refuses the 1e9 samples itself."""
    config = load_config(JOINT_PATH_YAML)
    spec = replace(config.path, duration=1e6)
    period = config.controller.period_ns
    refused(ConfigError, lambda: path_reference(spec, config.robot, period), 'path.max_samples')
    path = desired_path(spec, config.robot)
    refused(ConfigError, lambda: CachedReference(path, config.robot, period), 'path.max_samples')
    huge = replace(paper_config.path, duration=1e300)  # duration·1e9 overflows a float
    refused(ConfigError, lambda: path_reference(huge, paper_config.robot, period),
            'path.duration = 1e+300 s', 'path.max_samples')


def test_path_max_samples_is_the_bound_and_raises_it(paper_config, tmp_path):
    """The paper path has N = 5000 periods: max_samples 5000 accepts it, 4999 refuses it."""
    at = overlay(tmp_path, 'path: {max_samples: 5000}')
    assert load_config(PAPER_YAML, at).path.max_samples == 5000
    below = overlay(tmp_path, 'path: {max_samples: 4999}', 'below.yaml')
    refused(ConfigError, lambda: load_config(PAPER_YAML, below), '5000 control samples',
            'path.max_samples = 4999')
    raised = overlay(tmp_path, 'path: {duration: 15000.0, max_samples: 20000000}', 'raised.yaml')
    assert load_config(PAPER_YAML, raised).path.duration == 15000.0  # 1.5e7 samples allowed


# -- workers --------------------------------------------------------------------------------------

def test_ten_thousand_workers_are_refused_with_exit_2(tmp_path, capsys):
    """--workers 10000 (a hang before) without --scheduler: exit 2 naming the cores here."""
    cores = parallel.cores()
    with Timer() as timer:
        code = cli.main(['--config', str(PAPER_YAML), '--out', str(tmp_path / 'out'),
                         '--workers', '10000', '--no-progress'])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f'--workers = 10000 is more than the {cores} cores' in err
    assert f'at most {cores} workers' in err and '--scheduler' in err
    assert timer.elapsed < FAST_S, timer.elapsed
    assert not (tmp_path / 'out').exists()
    with pytest.raises(ValueError, match=f'more than the {cores} cores'):
        parallel.executor(workers=cores + 1)


# -- input files ----------------------------------------------------------------------------------

def test_dev_zero_as_the_urdf_is_refused_before_reading():
    """robot.urdf: /dev/zero (7.7 GB read before) is refused naming the path and the key."""
    refused(UrdfError, lambda: load_chain('/dev/zero', 'tip'), '/dev/zero: not a regular file')
    robot = replace(load_config(REPO / 'config' / 'paper_urdf.yaml').robot, urdf='/dev/zero')
    refused(ConfigError, lambda: robots.robot_chain(robot), 'robot.urdf: /dev/zero')


def test_a_fifo_and_a_folder_as_the_urdf_are_refused_without_blocking(tmp_path):
    """Opening a FIFO would block until a writer comes: it is refused from its stat."""
    fifo = tmp_path / 'arm.urdf'
    os.mkfifo(fifo)
    refused(UrdfError, lambda: load_chain(fifo, 'tip'), f'{fifo}: not a regular file')
    refused(UrdfError, lambda: load_chain(tmp_path, 'tip'), f'{tmp_path}: not a regular file')


def test_a_urdf_above_16_mib_is_refused_before_reading(tmp_path):
    """A sparse file of 16 MiB + 1 byte: refused from its size, the bound in the message."""
    big = tmp_path / 'big.urdf'
    with open(big, 'wb') as stream:
        stream.truncate(MAX_URDF_BYTES + 1)
    refused(UrdfError, lambda: load_chain(big, 'tip'), f'{big}: 16777217 bytes',
            'more than the 16777216 bytes (16 MiB)')


def test_dev_zero_as_the_config_is_refused_before_reading(tmp_path, capsys):
    """A config of /dev/zero, or above 1 MiB, is refused naming the path (and the bound)."""
    refused(ConfigError, lambda: load_config('/dev/zero'), '/dev/zero: not a regular file')
    refused(ConfigError, lambda: load_config(PAPER_YAML, '/dev/zero'), '/dev/zero')
    big = tmp_path / 'big.yaml'
    with open(big, 'wb') as stream:
        stream.truncate(MAX_CONFIG_BYTES + 1)
    refused(ConfigError, lambda: load_config(big), f'{big}: 1048577 bytes', '(1 MiB)')
    assert cli.main(['--config', '/dev/zero', '--out', str(tmp_path / 'out')]) == 2
    assert '/dev/zero: not a regular file' in capsys.readouterr().err


def test_a_config_that_is_not_utf8_is_refused_naming_the_path(tmp_path):
    path = tmp_path / 'latin1.yaml'
    text = '/**:\n  ros__parameters: {robot: {urdf: "bra\xe7o.urdf"}}\n'
    path.write_bytes(text.encode('latin-1'))
    refused(ConfigError, lambda: load_config(path), f'{path}: not UTF-8 text')


# -- numbers in YAML ------------------------------------------------------------------------------

FLOATS = ('1.0e12', '1e12', '-2.5E-3', '.5', '5.', '+1.5e+3', '2E3')


def test_floats_with_an_exponent_are_numbers(tmp_path):
    """1.0e12, 1e12, -2.5E-3 in a config are the numbers Python's float() reads from them."""
    path = overlay(tmp_path, 'robot: {K: 1.0e12, Jr: 1e12}\n'
                             'motor: {tau_stall: 4.24E-1}\n'
                             'path: {x: [1.05, 0.0, -2.5E-3]}')
    config = load_config(PAPER_YAML, path)
    assert config.robot.K == float('1.0e12') and config.robot.Jr == float('1e12')
    assert config.motor.tau_stall == float('4.24E-1')
    assert config.path.x == (1.05, 0.0, float('-2.5E-3'))
    for text in FLOATS:
        assert load_yaml(f'a: {text}') == {'a': float(text)}, text
    for text, value in (('10', 10), ('-3', -3), ('0x10', 16), ('010', 8), ('0', 0)):
        assert load_yaml(f'a: {text}') == {'a': value}, text


def test_the_yaml_numbers_are_rcls(tmp_path, ros_domain_id, monkeypatch):
    """load_yaml reads every scalar below as rclpy's node reads the same params file (`y`: a bool).

    Reference: rclpy 7.1.6's parameter overrides of a node given `--params-file` (parsed by
    rcl_yaml_param_parser). Where the two differ they both refuse the value as a config number:
    `inf` (rcl: a double, infinite; here the string 'inf') and `09` (rcl: 9.0; here '09').
    """
    import rclpy
    from rclpy.context import Context

    scalars = (*FLOATS, '10', '-3', '0x1F', '010', '+12', '1_000', '1:30', '0b101', '1_000.5',
               '.inf', 'true', 'abc', 'y', 'N', 'yes', 'off', 'x')
    params = {f'p{i}': text for i, text in enumerate(scalars)}
    path = overlay(tmp_path, '\n'.join(f'{k}: {v}' for k, v in params.items()))
    mine = load_yaml(path.read_text())['/**']['ros__parameters']
    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain_id))
    context = Context()
    rclpy.init(args=['--ros-args', '--params-file', str(path)], context=context,
               domain_id=ros_domain_id)
    try:
        node = rclpy.create_node('fjr_yaml_numbers', context=context)
        try:
            theirs = {k: p.value for k, p in node._parameter_overrides.items()}
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    for key, text in params.items():
        assert type(mine[key]) is type(theirs[key]) and mine[key] == theirs[key], (text, mine[key],
                                                                                   theirs[key])


def test_pyyaml_alone_reads_them_as_strings_and_dump_yaml_quotes_such_strings():
    """yaml.safe_load leaves 1.0e12 a string; yaml.safe_dump writes the string '1e5' bare.

    dump_yaml quotes what load_yaml would read as a number, so a dumped config reads back equal.
    """
    assert yaml.safe_load('a: 1.0e12') == {'a': '1.0e12'}
    assert yaml.safe_dump({'name': '1e5'}) == 'name: 1e5\n'
    data = {'name': '1e5', 'x': [1e20, 2.5e-3, 1e-300, 10, '010', '1_000', True, 'tip'],
            'coordinates': ['x', 'y'], 'letter': 'N'}  # (rcl reads a bare y or N as a bool)
    text = dump_yaml(data)
    assert "name: '1e5'" in text and load_yaml(text) == data


# -- joint states ---------------------------------------------------------------------------------

JOINTS = ('joint1', 'joint2')


def test_a_joint_state_naming_a_joint_twice_is_refused_naming_it():
    """joint1 twice (the first was taken silently before): refused, the duplicate named."""
    names = ('joint1', 'joint2', 'joint1', 'joint1_rotor', 'joint2_rotor', 'gripper', 'gripper')
    message = refused(JointNameError, lambda: joint_indices(names, JOINTS),
                      'joint state names gripper, joint1 more than once')
    assert not message.startswith("'")  # the message itself, not a KeyError's repr
    assert joint_indices(('joint2_rotor', 'joint1', 'joint2', 'joint1_rotor'), JOINTS) == (
        1, 2, 3, 0)


def test_twenty_thousand_name_orders_keep_eight():
    """20,000 orders (the controller's cache grew by 140 MB before): 8 kept, memory flat.

    Reference: joint_indices of each order; tracemalloc's count of the bytes still allocated
    after 10,000 and after 20,000 orders (each holds 55 names). Kept for good, an order costs
    ~640 B here (6.4 MB per 10,000, measured with a dict); the second 10,000 must add less than
    what 100 would.
    """
    orders = JointOrders(JOINTS)
    extra = tuple(f'sensor{i}' for i in range(50))
    rng = np.random.default_rng(5)

    def order(i):
        names = [*JOINTS, 'joint1_rotor', 'joint2_rotor', *extra, f'order{i}']
        return tuple(names[j] for j in rng.permutation(len(names)))

    tracemalloc.start()
    try:
        allocated = []
        for i in range(20_000):
            names = order(i)
            assert orders.indices(names) == joint_indices(names, JOINTS)
            if i + 1 in (10_000, 20_000):  # Python's free lists have filled by the first
                allocated.append(tracemalloc.get_traced_memory()[0])
    finally:
        tracemalloc.stop()
    assert len(orders) == ORDERS_KEPT == 8
    assert allocated[1] - allocated[0] < 64_000, allocated
    kept = orders.indices(names)  # the latest order is kept: looked up again, the same tuple
    assert orders.indices(names) is kept
