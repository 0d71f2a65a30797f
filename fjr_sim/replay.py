"""Replay torques logged on a real arm through the model, to compare the motion with the log.

    python -m fjr_sim.replay --config config/paper.yaml --payload 1.0 \
        --initial q1,q2,th1,th2,dq1,dq2,dth1,dth2 --torques in.csv --out out.csv

`in.csv` has the header `t,tau1,tau2` [s, N·m]. Each row's torques are measured torques: they are
applied as given (no motor-band clipping) from its t until the next row's t, and the replay ends at
the last row's t. `out.csv` has the header `t,q1,q2,th1,th2,dq1,dq2,dth1,dth2,tip_x,tip_y`, one row
per input row: the state at that row's time [rad, rad/s] and the tip [m]. The initial state is the
state at the first row's time. Times need not be evenly spaced.
"""

import argparse
import csv
import io
import itertools
import math
import sys

from fjr_sim import files
from fjr_sim.dynamics import ArmModel
from fjr_sim.integrate import advance
from fjr_sim.kinematics import forward
from fjr_sim.params import ConfigError, load_config
from fjr_sim.state import STATE_NAMES, State

TORQUE_COLUMNS = ('t', 'tau1', 'tau2')
OUT_COLUMNS = ('t', *STATE_NAMES, 'tip_x', 'tip_y')
_ROUNDING = 1e-9  # relative slack so that dt = n·period (up to rounding) gives n steps, not n + 1
# Longest replay in control periods (1000 s at 1 kHz, about 15 s of integration here): longer is
# almost surely a unit mistake (ms for s) and would integrate for hours.
MAX_PERIODS = 1_000_000


class ReplayError(ValueError):
    """The replay cannot run (bad input or a state that is no longer finite)."""


class TorqueFileError(ReplayError):
    """A torque file is malformed; `line` is the 1-based line number of the problem."""

    def __init__(self, path, line, message):
        super().__init__(f'{path}, line {line}: {message}')
        self.path, self.line = path, line


def read_torques(path):
    """Rows (t, tau1, tau2) [s, N·m] of a torque CSV; raises TorqueFileError naming the line.

    The header must name the columns t, tau1 and tau2 (others are ignored); every row must have
    as many fields as the header, finite numbers and strictly increasing t. Blank lines are
    skipped.
    """
    with open(path, newline='') as f:
        reader = csv.reader(f)
        try:
            return _parse(path, reader)
        except csv.Error as error:
            raise TorqueFileError(path, reader.line_num, f'not valid CSV: {error}') from None


def _header_index(path, header):
    """Column indices of t, tau1, tau2 in the header row (line 1)."""
    if header is None:
        raise TorqueFileError(
            path, 1, f'empty file; expected the header {",".join(TORQUE_COLUMNS)}')
    header = [name.strip() for name in header]
    missing = [name for name in TORQUE_COLUMNS if name not in header]
    if missing:
        raise TorqueFileError(path, 1, f'header {",".join(header)!r} lacks column(s) '
                              f'{", ".join(missing)}; expected {",".join(TORQUE_COLUMNS)}')
    duplicated = sorted({name for name in header if header.count(name) > 1})
    if duplicated:
        raise TorqueFileError(path, 1, f'duplicated column(s) {", ".join(duplicated)}')
    return [header.index(name) for name in TORQUE_COLUMNS], len(header)


def _parse(path, reader):
    index, width = _header_index(path, next(reader, None))
    rows = []
    for fields in reader:
        line = reader.line_num
        if not any(field.strip() for field in fields):
            continue
        if len(fields) != width:
            raise TorqueFileError(path, line, f'{len(fields)} field(s), the header has {width}')
        values = []
        for name, i in zip(TORQUE_COLUMNS, index, strict=True):
            try:
                value = float(fields[i])
            except ValueError:
                raise TorqueFileError(
                    path, line, f'{name} = {fields[i]!r} is not a number') from None
            if not math.isfinite(value):
                raise TorqueFileError(path, line, f'{name} = {fields[i]!r} is not finite')
            values.append(value)
        if rows and values[0] <= rows[-1][0]:
            raise TorqueFileError(
                path, line,
                f't = {values[0]!r} s does not increase (previous row: t = {rows[-1][0]!r} s)')
        rows.append(tuple(values))
    if not rows:
        raise TorqueFileError(path, reader.line_num + 1, 'no data rows after the header')
    return rows


def substeps_for(dt, period, plant_substeps):
    """RK4 substeps over `dt` [s], so that each step is at most period/plant_substeps [s]."""
    return plant_substeps * max(1, math.ceil(dt / period * (1.0 - _ROUNDING)))


def check_span(rows, period):
    """Refuse, before integrating, rows spanning more than MAX_PERIODS control periods."""
    span = rows[-1][0] - rows[0][0]
    if span / period > MAX_PERIODS:
        raise ReplayError(
            f'the torque rows span {span:.6g} s (t = {rows[0][0]:.6g} … {rows[-1][0]:.6g} s), '
            f'{span / period:.3g} control periods of {period:g} s: more than the {MAX_PERIODS:g} '
            'a replay integrates (are the times in seconds?)')


def replay(config, payload, x0, rows):
    """States [rad, rad/s] at every row time of `rows` (t, tau1, tau2), from `x0` at the first.

    Each row's torques [N·m] are held, unclipped, until the next row's time, integrated by
    fjr_sim.integrate.advance with RK4 steps no longer than the plant's (control period over
    plant.substeps). Refuses rows spanning more than MAX_PERIODS control periods.
    """
    model = ArmModel(config.robot, payload)
    period = config.controller.period_ns / 1e9
    x = tuple(float(v) for v in x0)
    if len(x) != len(STATE_NAMES) or not all(math.isfinite(v) for v in x):
        raise ReplayError(f'the initial state needs {len(STATE_NAMES)} finite values '
                          f'({",".join(STATE_NAMES)}), got {x0!r}')
    check_span(rows, period)
    states = [State(*x)]
    for (t, tau1, tau2), (t_next, _, _) in itertools.pairwise(rows):
        dt = t_next - t
        substeps = substeps_for(dt, period, config.plant.substeps)
        try:
            x = advance(model, x, tau1, tau2, dt, substeps)
        except (ValueError, OverflowError) as error:  # math.cos(inf) once an angle overflows
            x = (math.nan,) * len(STATE_NAMES)
            detail = str(error)
        else:
            detail = repr(x)
        if not all(math.isfinite(v) for v in x):
            raise ReplayError(f'the state is no longer finite at t = {t_next!r} s: {detail}')
        states.append(State(*x))
    return states


def write_states(path, robot, rows, states):
    """Write the OUT_COLUMNS CSV of states at the row times (repr() floats), atomically."""
    text = io.StringIO(newline='')
    writer = csv.writer(text)
    writer.writerow(OUT_COLUMNS)
    for (t, _, _), s in zip(rows, states, strict=True):
        tip = forward(robot.l1, robot.l2, s.q1, s.q2)
        writer.writerow([repr(float(v)) for v in (t, *s, *tip)])
    files.write_text(path, text.getvalue())


def _initial(text):
    try:
        values = tuple(float(v) for v in text.split(','))
    except ValueError:
        values = ()
    if len(values) != len(STATE_NAMES) or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f'--initial takes {len(STATE_NAMES)} comma-separated finite numbers '
            f'{",".join(STATE_NAMES)} [rad, rad/s], got {text!r}')
    return values


def main(argv=None):
    """Command line: replay a torque CSV, write the states; exit code 0, or 2 on bad input."""
    parser = argparse.ArgumentParser(prog='python -m fjr_sim.replay', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', required=True,
                        help='ROS 2 parameters YAML (config/paper.yaml)')
    parser.add_argument('--payload', type=float, required=True, help='payload at the tip [kg]')
    parser.add_argument('--initial', type=_initial, required=True,
                        help='state at the first row: ' + ','.join(STATE_NAMES) + ' [rad, rad/s]')
    parser.add_argument('--torques', required=True,
                        help='CSV with the header t,tau1,tau2 [s, N·m]')
    parser.add_argument('--out', required=True, help='CSV of the states at the row times')
    args = parser.parse_args(argv)
    try:
        files.check_output_file(args.out)
        config = load_config(args.config)
        rows = read_torques(args.torques)
        states = replay(config, args.payload, args.initial, rows)
        write_states(args.out, config.robot, rows, states)
    except (ConfigError, ReplayError, OSError, UnicodeDecodeError, csv.Error) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
