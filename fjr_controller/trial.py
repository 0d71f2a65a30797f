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
import functools
import io
import math
import sys
from typing import NamedTuple

import numpy as np

from fjr_controller.gains import resolve_gains
from fjr_controller.initial_state import initial_state
from fjr_controller.laws import make_law
from fjr_controller.reference import CachedReference
from fjr_sim import files
from fjr_sim.clock import sample_count, sample_time
from fjr_sim.dynamics import ArmModel
from fjr_sim.motor import torque_band
from fjr_sim.params import ConfigError, load_config
from fjr_sim.path import DesiredPath, PathError
from fjr_sim.plant import Plant, divergence_reason
from fjr_sim.state import STATE_NAMES
from fjr_sim.truth import draw_config, true_robot

CSV_COLUMNS = ('t', *STATE_NAMES, 'tau1_cmd', 'tau2_cmd', 'tau1', 'tau2', 'tip_x', 'tip_y',
               'tip_x_d', 'tip_y_d', 'tip_error', 'utilization',
               *(f'{name}_measured' for name in STATE_NAMES))


@functools.lru_cache(maxsize=8)
def path_reference(path_spec, robot, period_ns):
    """Validated desired path and its joint reference cached at the control samples."""
    path = DesiredPath(path_spec, robot)
    path.validate(period_ns)
    return CachedReference(path, period_ns)


class TrialSetup(NamedTuple):
    """What one trial needs before its first step."""

    config: object  # fjr_sim.params.Config
    payload: float  # true payload [kg]
    model_payload: float  # payload in the controller's model [kg]
    true_robot: object  # the Robot the plant simulates (fjr_sim.truth)
    gains: tuple
    reference: CachedReference
    law: object  # fjr_controller.laws law
    x0: tuple  # initial State
    period_ns: int
    steps: int  # N: samples are k = 0 … N


def setup_trial(config, payload):
    """Law, gains and initial state of `config.controller` for a trial with `payload` [kg]."""
    spec = config.controller
    period_ns = spec.period_ns
    reference = path_reference(config.path, config.robot, period_ns)
    model_payload = payload if spec.model_knows_payload else spec.model_payload
    model = ArmModel(config.robot, model_payload)
    gains = resolve_gains(spec)
    law = make_law(spec.method, model, reference, gains)
    x0 = initial_state(spec.method, spec.initial_state, model, reference(0.0))
    return TrialSetup(config, float(payload), float(model_payload),
                      true_robot(config.robot, config.plant_error), gains, reference, law,
                      tuple(x0), period_ns, sample_count(config.path.duration, period_ns))


class Samples(NamedTuple):
    """What the lockstep loop records at every sample it reached."""

    states: list  # true states
    commands: list  # commanded torques [N·m]
    reason: str  # '' unless the trial diverged
    measured: list  # what the sensors gave the controller


def simulate(setup):
    """Run the lockstep loop; returns its Samples.

    At each sample k: record the true state and what the sensors give, stop if it ran away,
    compute the command from the measurement, stop if it is not finite, and (k < N) hold it,
    clipped to the motor band, over one period.
    """
    c = setup.config
    plant = Plant(setup.true_robot, c.motor, c.plant, setup.payload, setup.period_ns, setup.x0,
                  c.sensing)
    torque = setup.law.torque
    states, measured, commands = [], [], []
    reason = ''
    for k in range(setup.steps + 1):
        t = sample_time(k, setup.period_ns)
        states.append(plant.state)
        seen = plant.measurement()
        measured.append(seen)
        reason = plant.runaway()
        if reason:
            commands.append((math.nan, math.nan))
            break
        tau1, tau2 = torque(t, seen)
        commands.append((tau1, tau2))
        if not (math.isfinite(tau1) and math.isfinite(tau2)):
            reason = f'the commanded torque is not finite ({tau1!r}, {tau2!r})'
            break
        if k < setup.steps:
            plant.step(tau1, tau2)
    if reason:
        reason = divergence_reason(sample_time(len(states) - 1, setup.period_ns), reason)
    return Samples(states, commands, reason, measured)


@dataclass
class Trial:
    """Time series of one trial at every control sample (SI units) and its verdict."""

    method: str
    payload: float  # [kg]
    model_payload: float  # [kg]
    gains: tuple
    t: np.ndarray  # (n,) [s]
    state: np.ndarray  # (n, 8) true state, fjr_sim.state layout
    measured: np.ndarray  # (n, 8) what the controller saw (fjr_sim.sensing)
    tau_cmd: np.ndarray  # (n, 2) commanded [N·m]
    tau: np.ndarray  # (n, 2) applied, after the motor band [N·m]
    tip: np.ndarray  # (n, 2) [m]
    tip_d: np.ndarray  # (n, 2) desired [m]
    tip_error: np.ndarray  # (n,) distance tip to desired point [m]
    joint_utilization: np.ndarray  # (n, 2) commanded torque / band limit on its side [-]
    reason: str  # '' or why the trial diverged
    complete: bool  # every sample of the path was reached

    @property
    def utilization(self):
        """The larger of the two joints' utilization at each sample [-]."""
        return np.max(self.joint_utilization, axis=1)

    @property
    def diverged(self):
        """The trial ended early (non-finite or runaway state or command)."""
        return bool(self.reason)

    def summary(self):
        """Max utilization (joint, time), max tip error (time), divergence: plain floats."""
        u = np.where(np.isnan(self.joint_utilization), np.inf, self.joint_utilization)
        k, joint = np.unravel_index(int(np.argmax(u)), u.shape)
        e = np.where(np.isnan(self.tip_error), np.inf, self.tip_error)
        ke = int(np.argmax(e))
        return {
            'method': self.method, 'payload_kg': self.payload,
            'model_payload_kg': self.model_payload, 'gains': list(self.gains),
            'max_utilization': float(u[k, joint]), 'utilization_joint': int(joint) + 1,
            'utilization_time_s': float(self.t[k]),
            'max_tip_error_m': float(e[ke]), 'tip_error_time_s': float(self.t[ke]),
            'samples': len(self.t), 'diverged': self.diverged, 'reason': self.reason,
        }

    def rows(self):
        """CSV rows in CSV_COLUMNS order."""
        return np.column_stack((self.t, self.state, self.tau_cmd, self.tau, self.tip, self.tip_d,
                                self.tip_error, self.utilization, self.measured))


def evaluate_samples(setup, states, commands, reason='', measured=None):
    """The Trial of recorded true states (n × 8) and commands (n × 2) of a trial set up by `setup`.

    `measured` (n × 8) is what the controller saw; None: the true states (exact sensing). The
    verdict uses the true states: the true tip for accuracy, the true rotor speeds for the band.
    """
    config = setup.config
    state = np.asarray(states, dtype=float).reshape(-1, len(STATE_NAMES))
    seen = state if measured is None else np.asarray(measured, dtype=float).reshape(state.shape)
    tau_cmd = np.asarray(commands, dtype=float).reshape(-1, 2)
    n = len(state)
    reference = setup.reference
    t = reference.times[:n].copy()  # a trial's samples are the first n of its path's
    speed = state[:, [STATE_NAMES.index('dth1'), STATE_NAMES.index('dth2')]]
    lo, hi = torque_band(config.motor, speed)
    tau = np.minimum(np.maximum(tau_cmd, lo), hi)
    limit = np.where(tau_cmd >= 0.0, hi, -lo)
    with np.errstate(divide='ignore', invalid='ignore', over='ignore'):
        joint_utilization = np.where(limit > 0.0, np.abs(tau_cmd) / limit, np.inf)
    joint_utilization[np.isnan(tau_cmd)] = np.nan
    r = config.robot
    q1 = state[:, STATE_NAMES.index('q1')]
    q12 = q1 + state[:, STATE_NAMES.index('q2')]
    tip = np.column_stack((r.l1 * np.cos(q1) + r.l2 * np.cos(q12),
                           r.l1 * np.sin(q1) + r.l2 * np.sin(q12)))
    tip_d = reference.tips[:n].copy()
    tip_error = np.hypot(tip[:, 0] - tip_d[:, 0], tip[:, 1] - tip_d[:, 1])
    return Trial(config.controller.method, setup.payload, setup.model_payload, setup.gains, t,
                 state, seen, tau_cmd, tau, tip, tip_d, tip_error, joint_utilization, reason,
                 complete=(n == setup.steps + 1 and not reason))


def run_trial(config, payload):
    """Run `config.controller` with `payload` [kg] along the path; returns the Trial."""
    setup = setup_trial(config, payload)
    states, commands, reason, measured = simulate(setup)
    return evaluate_samples(setup, states, commands, reason,
                            None if config.sensing.exact else measured)


def write_csv(trial, path):
    """Write the trial's time series with the header CSV_COLUMNS (atomically)."""
    text = io.StringIO(newline='')
    writer = csv.writer(text)
    writer.writerow(CSV_COLUMNS)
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


NUMBER_LIST_OPTIONS = ('--poles', '--gains', '--sweep-poles', '--optimize-poles')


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
    parser.add_argument('--method', help='link_fl | rotor_fl | joint_fl | feedforward')
    parser.add_argument('--poles', type=floats,
                        help='closed-loop poles [1/s], e.g. -10 or -5,-10,-15,-20')
    parser.add_argument('--gains', type=floats, help='explicit gains k0,k1,… (rotor_fl: kp,kd)')
    parser.add_argument('--rate-hz', type=float, help='control rate [Hz]')
    parser.add_argument('--initial-state', help='design | rest')
    parser.add_argument('--model-payload', type=float,
                        help="payload in the controller's model [kg] (default: the true payload)")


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
    s = trial.summary()
    print(f"method {s['method']}, payload {s['payload_kg']:g} kg, gains {s['gains']}")
    print(f"max utilization {s['max_utilization']:.4f} (joint {s['utilization_joint']}, "
          f"t = {s['utilization_time_s']:.3f} s)")
    print(f"max tip error {s['max_tip_error_m'] * 1e3:.4f} mm (t = {s['tip_error_time_s']:.3f} s)")
    print('diverged: ' + (s['reason'] if s['diverged'] else 'no'))
    if args.out:
        print(f'wrote {len(trial.t)} samples to {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
