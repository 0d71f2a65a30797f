"""One trial: a control law drives the plant along the desired path; every control sample recorded.

    python -m fjr_controller.trial --config config/paper.yaml --method link_fl --payload 1.0 \
        --out trial.csv

The trial is a pure function (no ROS) reused by the DLCC search and, sample by sample, by the ROS
nodes: `setup_trial` gives the law and the initial state, `simulate` runs the lockstep loop, and
`evaluate_samples` turns recorded states and commands into the trial's time series and summary.
"""

import argparse
import csv
from dataclasses import dataclass, replace
import io
import math
import sys
from typing import NamedTuple

import numpy as np

from fjr_controller import engine
from fjr_controller.gains import resolve_gains
from fjr_controller.laws import LAWS
from fjr_controller.predictor import Predictor
from fjr_controller.verdict import evaluate, summary
from fjr_sim import files
from fjr_sim import robot as robots
from fjr_sim.clock import sample_count, sample_time
from fjr_sim.compiled import BufferedCall
from fjr_sim.ik import arm_pose
from fjr_sim.motor_band import band
from fjr_sim.params import ConfigError, load_config
from fjr_sim.path import PathError
from fjr_sim.plant import Plant, divergence_reason, first_runaway, runaway_reason
from fjr_sim.reference import path_reference
from fjr_sim.sensing import scaled_noise
from fjr_sim.state import link_angles, rotor_speeds, state_names
from fjr_sim.truth import draw_config


def csv_columns(n):
    """Trial CSV header for n joints."""
    names = state_names(n)
    joints = range(1, n + 1)
    return ('t', *names, *(f'tau{i}_cmd' for i in joints), *(f'tau{i}' for i in joints),
            'tip_x', 'tip_y', 'tip_z', 'tip_x_d', 'tip_y_d', 'tip_z_d', 'tip_error',
            'utilization', *(f'{name}_measured' for name in names))


class Controller:
    """The trial's control law on the controller's model: `torque(t, seen) -> tau` [N·m].

    The compiled law Function of fjr_controller.engine, fed the reference jet at t (past the
    path's end, its final pose at rest). The reference loop and the controller node call it.
    """

    def __init__(self, chain, gravity, method, reference, pm, gains):
        self.reference, self.pm, self.gains = reference, pm, np.asarray(gains, dtype=float)
        self._call = BufferedCall(engine.law_function(chain, gravity, method))

    def torque(self, t, x):
        """Commanded torques (tuple) at time t [s] for what the controller sees, x."""
        return tuple(self._call(x, self.reference.column(t), self.pm, self.gains)[0].tolist())


class TrialSetup(NamedTuple):
    """What one trial needs before its first step."""

    config: object  # fjr_sim.params.Config
    payload: float  # true payload [kg]
    model_payload: float  # payload in the controller's model [kg]
    gains: tuple
    reference: object  # fjr_sim.reference.CachedReference
    law: Controller
    x0: tuple  # initial state (fjr_sim.state layout)
    period_ns: int
    steps: int  # N: samples are k = 0 … N
    chain: object  # fjr_sim.urdf.Chain
    pp: np.ndarray  # true plant parameters (fjr_sim.arm.param_layout)
    pm: np.ndarray  # the controller's model parameters
    motor: np.ndarray  # [tau_stall (n), w_noload (n)]


def setup_trial(config, payload):
    """Law, gains and initial state of `config.controller` for a trial with `payload` [kg]."""
    spec = config.controller
    period_ns = spec.period_ns
    chain = robots.robot_chain(config.robot)
    reference = path_reference(config.path, config.robot, period_ns)
    model_payload = payload if spec.model_knows_payload else spec.model_payload
    pm = robots.parameters(config.robot, model_payload)
    pp = robots.parameters(config.robot, payload, config.plant_error)
    gains = resolve_gains(spec)
    r0 = reference.R[:, 0]
    n = chain.n
    if spec.initial_state == 'rest':  # unloaded springs: th = q, θ̇ = q̇
        x0 = np.concatenate([r0[:n], r0[:n], r0[n:2 * n], r0[n:2 * n]])
    else:
        design = engine.design_state_function(chain, config.robot.gravity, spec.method)
        x0 = np.asarray(design(r0, pm).full()).reshape(-1)
    law = Controller(chain, config.robot.gravity, spec.method, reference, pm, gains)
    return TrialSetup(config, float(payload), float(model_payload), gains, reference, law,
                      tuple(x0.tolist()), period_ns, sample_count(config.path.duration, period_ns),
                      chain, pp, pm, robots.motor_vector(config.motor, n))


class Samples(NamedTuple):
    """What a trial recorded at every sample it reached."""

    states: np.ndarray  # true states (k × 4n)
    commands: np.ndarray  # commanded torques (k × n) [N·m]
    reason: str  # '' unless the trial diverged
    measured: np.ndarray  # what the sensors gave the controller (k × 4n)


def simulate(setup):
    """The reference loop, one sample at a time; returns its Samples.

    At each sample k: record the true state and what the sensors give, stop if it ran away,
    compute the command from the measurement (looked ahead by controller.predict_steps:
    fjr_controller.predictor), stop if it is not finite, and (k < N) hold it, clipped to the
    motor band, over one period. The ROS nodes run this loop across processes.
    """
    c = setup.config
    plant = Plant(c.robot, c.motor, c.plant, setup.payload, setup.period_ns, setup.x0,
                  c.sensing, c.plant_error)
    torque = setup.law.torque
    predictor = Predictor(setup)
    states, measured, commands = [], [], []
    reason = ''
    for k in range(setup.steps + 1):
        t = sample_time(k, setup.period_ns)
        states.append(plant.state)
        seen = plant.measurement()
        measured.append(seen)
        reason = plant.runaway()
        if reason:
            commands.append((math.nan,) * plant.n)
            break
        tau = torque(t, predictor.ahead(seen))
        predictor.sent(tau)
        commands.append(tau)
        if not all(math.isfinite(v) for v in tau):
            reason = torque_reason(tau)
            break
        if k < setup.steps:
            plant.step(tau)
    if reason:
        reason = divergence_reason(sample_time(len(states) - 1, setup.period_ns), reason)
    return Samples(np.array(states), np.array(commands), reason, np.array(measured))


def torque_reason(tau):
    """Why a command is not one: its non-finite torques."""
    return f'the commanded torque is not finite ({", ".join(repr(float(v)) for v in tau)})'


def _stop(states, commands, spec):
    """(sample where the loop stops, 'state' | 'command') in the rows so far, or (None, '')."""
    k_state = first_runaway(states, spec)
    rows = len(commands) if k_state is None else k_state
    bad = np.flatnonzero(~np.all(np.isfinite(commands[:rows]), axis=1))
    if bad.size:
        return int(bad[0]), 'command'
    if k_state is not None:
        return k_state, 'state'
    return None, ''


def _runs_away(states, commands, spec):
    """Whether a block of states or commands has a runaway or non-finite value."""
    return not np.isfinite(commands).all() or first_runaway(states, spec) is not None


def simulate_fast(setup):
    """The same trial as `simulate`, by the compiled engine (fjr_controller.engine).

    Identical Samples, bit for bit: the engine runs the loop's expressions, and the samples after
    the loop would have stopped are cut.
    """
    c = setup.config
    n = setup.chain.n
    samples = setup.steps + 1
    sensing = c.sensing
    noise = scaled_noise(sensing, n, samples) if not sensing.exact else np.zeros((samples, 0))
    x0 = np.asarray(setup.x0)
    m0 = _measured_start(x0, noise, sensing)
    spec = c.plant
    states, taus, seen = engine.run_chunks(
        setup.chain, c.robot.gravity, c.controller.method, spec.substeps, sensing, x0, m0,
        setup.reference.R, noise.T, setup.pp, setup.pm, np.asarray(setup.gains, dtype=float),
        setup.motor, setup.period_ns / 1e9, lambda s, t: _runs_away(s, t, spec),
        c.controller.predict_steps)
    k, kind = _stop(states, taus, spec)
    reason = ''
    if kind == 'state':
        states, seen = states[:k + 1], seen[:k + 1]
        taus = np.concatenate([taus[:k], np.full((1, n), math.nan)])
        reason = runaway_reason(states[k].tolist(), spec, state_names(n))
    elif kind == 'command':
        states, seen, taus = states[:k + 1], seen[:k + 1], taus[:k + 1]
        reason = torque_reason(taus[k])
    else:
        states, seen, taus = states[:samples], seen[:samples], taus[:samples]
    if reason:
        reason = divergence_reason(sample_time(len(states) - 1, setup.period_ns), reason)
    if sensing.exact:
        seen = states
    return Samples(states, taus, reason, seen)


def _measured_start(x0, noise, sensing):
    """m_0, the measurement of sample 0 (fjr_sim.sensing's formula), which fills the delay line."""
    if sensing.exact:
        return x0
    m = [a + b for a, b in zip(x0.tolist(), noise[0].tolist())]
    res = sensing.encoder_resolution
    if res > 0.0:
        for i in range(len(m) // 2):
            m[i] = res * math.floor(m[i] / res + 0.5)
    return np.array(m)


@dataclass
class Trial:
    """Time series of one trial at every control sample (SI units) and its verdict."""

    method: str
    payload: float  # [kg]
    model_payload: float  # [kg]
    gains: tuple
    t: np.ndarray  # (k,) [s]
    state: np.ndarray  # (k, 4n) true state, fjr_sim.state layout
    measured: np.ndarray  # (k, 4n) what the controller saw (fjr_sim.sensing)
    tau_cmd: np.ndarray  # (k, n) commanded [N·m]
    tau: np.ndarray  # (k, n) applied, after the motor band [N·m]
    tip: np.ndarray  # (k, 3) [m]
    tip_d: np.ndarray  # (k, 3) desired [m]
    tip_error: np.ndarray  # (k,) distance tip to desired point [m]
    orientation_error: np.ndarray  # (k,) angle of the tip frame from its desired rotation [rad]
    joint_utilization: np.ndarray  # (k, n) commanded torque / band limit on its side [-]
    reason: str  # '' or why the trial diverged
    complete: bool  # every sample of the path was reached

    @property
    def n(self):
        """Number of joints."""
        return self.tau_cmd.shape[1]

    @property
    def utilization(self):
        """The largest joint utilization at each sample [-]."""
        return np.max(self.joint_utilization, axis=1)

    @property
    def diverged(self):
        """The trial ended early (non-finite or runaway state or command)."""
        return bool(self.reason)

    def rows(self):
        """CSV rows in csv_columns(n) order."""
        return np.column_stack((self.t, self.state, self.tau_cmd, self.tau, self.tip, self.tip_d,
                                self.tip_error, self.utilization, self.measured))


def evaluate_samples(setup, states, commands, reason='', measured=None):
    """The Trial of recorded true states (k × 4n) and commands (k × n) of a trial of `setup`.

    `measured` (k × 4n) is what the controller saw; None: the true states (exact sensing). The
    verdict uses the true states: the true tip for accuracy, the true rotor speeds for the band;
    the orientation error is the true tip frame's rotation from the reference's (reported only).
    """
    n = setup.chain.n
    state = np.asarray(states, dtype=float).reshape(-1, 4 * n)
    seen = state if measured is None else np.asarray(measured, dtype=float).reshape(state.shape)
    k = len(state)
    reference = setup.reference
    t = reference.times[:k].copy()  # a trial's samples are the first k of its path's
    return _trial(setup, t, state, seen, commands, reference.tips[:k].copy(),
                  reference.rotations[:k], reason, complete=(k == setup.steps + 1 and not reason))


def evaluate_stamped(setup, times, states, commands):
    """The Trial of a run on a real arm: measured states (k × 4n) at path times `times` [s].

    No true state exists: the constraints are judged on the measured one (the tip of the
    measured link angles against the desired tip at each state's own time, the commanded torque
    against the band at the measured rotor speed). `commands` are the law's torques answering
    those states. Complete when the samples cover the path to within a period at both ends.
    """
    n = setup.chain.n
    state = np.asarray(states, dtype=float).reshape(-1, 4 * n)
    t = np.asarray(times, dtype=float)
    period = setup.period_ns / 1e9
    complete = len(t) > 0 and t[0] <= period and t[-1] >= setup.config.path.duration - period
    return _trial(setup, t, state, state, commands, *setup.reference.poses_at(t), '', complete)


def _trial(setup, t, state, seen, commands, tip_d, rotations_d, reason, complete):
    """The Trial of samples at times t: the band's torque, utilization, tip and orientation.

    The errors are against the desired tips (k × 3) and tip-frame rotations (k × 3 × 3).
    """
    config = setup.config
    n = setup.chain.n
    tau_cmd = np.asarray(commands, dtype=float).reshape(-1, n)
    lo, hi = band(setup.motor, rotor_speeds(state))
    tau = np.minimum(np.maximum(tau_cmd, lo), hi)
    limit = np.where(tau_cmd >= 0.0, hi, -lo)
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        joint_utilization = np.where(limit > 0.0, np.abs(tau_cmd) / limit, np.inf)
    joint_utilization[np.isnan(tau_cmd)] = np.nan
    with np.errstate(invalid='ignore', over='ignore'):
        tip = robots.numeric(config.robot).tips(link_angles(state))
        tip_error = np.linalg.norm(tip - tip_d, axis=1)
        orientation = arm_pose(setup.chain).orientation_errors(link_angles(state), rotations_d)
    return Trial(config.controller.method, setup.payload, setup.model_payload, setup.gains, t,
                 state, seen, tau_cmd, tau, tip, tip_d, tip_error, orientation,
                 joint_utilization, reason, complete)


def run_trial(config, payload):
    """Run `config.controller` with `payload` [kg] along the path; returns the Trial."""
    setup = setup_trial(config, payload)
    states, commands, reason, measured = simulate_fast(setup)
    return evaluate_samples(setup, states, commands, reason,
                            None if config.sensing.exact else measured)


def write_csv(trial, path):
    """Write the trial's time series with the header csv_columns(n) (atomically)."""
    text = io.StringIO(newline='')
    writer = csv.writer(text)
    writer.writerow(csv_columns(trial.n))
    for row in trial.rows():
        writer.writerow([repr(float(v)) for v in row])
    files.write_text(path, text.getvalue())


def floats(text):
    """Argparse type of a comma-separated list of numbers, e.g. '-5,-10'."""
    try:
        values = tuple(float(v) for v in text.split(','))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f'expected comma-separated numbers, got {text!r}') from None
    if not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f'expected finite numbers, got {text!r}')
    return values


NUMBER_LIST_OPTIONS = ('--poles', '--gains', '--sweep-poles', '--optimize-poles', '--axial',
                       '--radial')


def _negative_number(text):
    return len(text) > 1 and text[0] == '-' and (text[1].isdigit() or text[1] == '.')


def attach_number_lists(argv):
    """Turn `--poles -5,-10` into `--poles=-5,-10`, which argparse would take for an option."""
    argv = list(sys.argv[1:] if argv is None else argv)
    out = []
    i = 0
    while i < len(argv):
        if argv[i] in NUMBER_LIST_OPTIONS and i + 1 < len(argv) and _negative_number(argv[i + 1]):
            out.append(f'{argv[i]}={argv[i + 1]}')
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def apply_overrides(config, args):
    """Config with the command-line controller overrides applied (validated again)."""
    changes = {}
    if args.method is not None:
        changes['method'] = args.method
    if args.poles is not None:
        changes['poles'] = args.poles
    if args.gains is not None:
        changes['gains'] = args.gains
    if args.rate_hz is not None:
        changes['rate_hz'] = args.rate_hz
    if args.initial_state is not None:
        changes['initial_state'] = args.initial_state
    if args.model_payload is not None:
        changes['model_knows_payload'] = False
        changes['model_payload'] = args.model_payload
    if args.predict_steps is not None:
        changes['predict_steps'] = args.predict_steps
    return replace(config, controller=replace(config.controller, **changes))


def add_truth_options(parser):
    """The options of the true plant shared by the trial and study commands."""
    parser.add_argument('--draw', type=int,
                        help='run on robust draw N of the config (its true plant and noise seed)')


def apply_truth(config, args):
    """Config of robust draw `args.draw` (fjr_sim.truth.draw_config), else `config`."""
    if args.draw is None:
        return config
    return draw_config(config, args.draw)


def add_controller_options(parser):
    """The controller options shared by the trial and study commands."""
    parser.add_argument('--method', help=' | '.join(LAWS))
    parser.add_argument('--poles', type=floats,
                        help='closed-loop poles [1/s], e.g. -10 or -5,-10,-15,-20')
    parser.add_argument('--gains', type=floats, help='explicit gains k0,k1,… (rotor_fl: kp,kd)')
    parser.add_argument('--rate-hz', type=float, help='control rate [Hz]')
    parser.add_argument('--initial-state', help='design | rest')
    parser.add_argument('--model-payload', type=float,
                        help="payload in the controller's model [kg] (default: the true payload)")
    parser.add_argument('--predict-steps', type=int,
                        help='controller.predict_steps: periods the law looks ahead')


def main(argv=None):
    """Command line: run one trial, write its CSV, print its summary."""
    parser = argparse.ArgumentParser(prog='python -m fjr_controller.trial', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', required=True, action='append',
                        help='ROS 2 parameters YAML (config/paper.yaml); again: overrides')
    parser.add_argument('--payload', type=float, required=True, help='true payload [kg]')
    parser.add_argument('--out', help='CSV of every control sample')
    add_controller_options(parser)
    add_truth_options(parser)
    args = parser.parse_args(attach_number_lists(argv))
    try:
        if args.out:
            files.check_output_file(args.out)
        config = apply_truth(apply_overrides(load_config(*args.config), args), args)
        trial = run_trial(config, args.payload)
    except (ConfigError, PathError, OSError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    if args.out:
        write_csv(trial, args.out)
    s = summary(trial, evaluate(trial, config.study.r_p))
    print(f"method {s['method']}, payload {s['payload_kg']:g} kg, gains {s['gains']}")
    print(f"max utilization {s['max_utilization']:.4f} (joint {s['utilization_joint']}, "
          f"t = {s['utilization_time_s']:.3f} s)")
    print(f"max tip error {s['max_tip_error_m'] * 1e3:.4f} mm (t = {s['tip_error_time_s']:.3f} s)")
    print('diverged: ' + (s['reason'] if s['diverged'] else 'no'))
    print(f'verdict (R_p = {config.study.r_p * 1e3:g} mm): '
          + ('pass' if s['passed'] else f"fail: {s['binding']}"))
    if args.out:
        print(f'wrote {len(trial.t)} samples to {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
