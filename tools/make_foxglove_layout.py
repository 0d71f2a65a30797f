"""Write fjr's Foxglove layout (config/foxglove_layout.json) for a study configuration.

    python tools/make_foxglove_layout.py                       # config/paper.yaml's study
    python tools/make_foxglove_layout.py --config my.yaml --out my_layout.json

Foxglove's layout JSON as its app exports and imports it (configById, globalVariables,
userNodes, layout): a 3D panel in the base link (the URDF of /robot_description placed by /tf,
which the panel reads by itself, the desired path and tip markers), a plot of the tip error
|/fjr/tip − /fjr/tip_desired| [m] against R_p (study.r_p) and a plot of the commanded torques
against the motors' torque–speed band at the rotor speeds of /joint_states (motor.*,
fjr_sim.plant_step.band_clip). The two derived series come from the layout's user scripts
(TypeScript, run by Foxglove), which take R_p and the motor constants from the configuration.
docs/ros.md says what each panel shows live and in a recording;
test/test_foxglove_layout.py checks that this script reproduces the file.
"""

import argparse
import json
from pathlib import Path
import sys

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))  # fjr_sim, when run as `python tools/make_foxglove_layout.py`

from fjr_sim import robot as robots  # noqa: E402
from fjr_sim.params import joint_values, load_config  # noqa: E402
from fjr_sim.topics import (  # noqa: E402
    COMMAND_TOPIC,
    PATH_MARKERS_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    STATE_TOPIC,
    TIP_MARKERS_TOPIC,
)

DEFAULT_CONFIG = REPO / 'config' / 'paper.yaml'
DEFAULT_OUT = REPO / 'config' / 'foxglove_layout.json'
TIP_TOPIC, TIP_DESIRED_TOPIC = '/fjr/tip', '/fjr/tip_desired'  # recorded by the supervisor
TIP_ERROR_TOPIC = '/studio_script/fjr_tip_error'  # the user scripts' outputs
BAND_TOPIC = '/studio_script/fjr_torque_band'
THREE_D, TIP_PLOT, TORQUE_PLOT = '3D!fjr_arm', 'Plot!fjr_tip_error', 'Plot!fjr_torque'

TIP_ERROR_SCRIPT = """\
// fjr: tip error |/fjr/tip - /fjr/tip_desired| [m] of each sample, beside R_p (study.r_p).
// Both topics are in a trial's recording (geometry_msgs/PointStamped, one per sample).
import { Input } from "./types";

type Output = { error: number; r_p: number };

export const inputs = ["%(tip)s", "%(desired)s"];
export const output = "%(output)s";

const R_P = %(r_p)r; // [m], study.r_p of %(config)s
const waiting = new Map<string, { topic: string; x: number; y: number; z: number }>();

export default function script(
  event: Input<"%(tip)s"> | Input<"%(desired)s">,
): Output | undefined {
  const { header, point } = event.message;
  const key = `${header.stamp.sec}.${header.stamp.nanosec}`;
  const other = waiting.get(key);
  if (other === undefined || other.topic === event.topic) {
    waiting.set(key, { topic: event.topic, x: point.x, y: point.y, z: point.z });
    return undefined;
  }
  waiting.delete(key);
  const error = Math.hypot(point.x - other.x, point.y - other.y, point.z - other.z);
  return { error, r_p: R_P };
}
"""

BAND_SCRIPT = """\
// fjr: the motors' torque-speed band [N m] at the rotor speeds of /joint_states (the
// <joint>_rotor entries): from -tau_stall*(1 + w/w_noload) to tau_stall*(1 - w/w_noload),
// paper eq. 9 (fjr_sim.plant_step.band_clip).
import { Input } from "./types";

type Output = { upper: number[]; lower: number[] };

export const inputs = ["%(states)s"];
export const output = "%(output)s";

const TAU_STALL = %(tau_stall)s; // [N m] per joint, motor.tau_stall of %(config)s
const W_NOLOAD = %(w_noload)s; // [rad/s] per joint, motor.w_noload
const ROTORS = %(rotors)s;

export default function script(event: Input<"%(states)s">): Output | undefined {
  const { name, velocity } = event.message;
  const upper: number[] = [];
  const lower: number[] = [];
  for (let i = 0; i < ROTORS.length; i++) {
    const k = name.indexOf(ROTORS[i]);
    if (k < 0 || k >= velocity.length) {
      return undefined;
    }
    const drop = (TAU_STALL[i] / W_NOLOAD[i]) * velocity[k];
    upper.push(TAU_STALL[i] - drop);
    lower.push(-TAU_STALL[i] - drop);
  }
  return { upper, lower };
}
"""


def series(value, label, color=None, dashed=False):
    """A Plot panel series: the FoxQL path `value` against its message's receive (log) time."""
    out = {'value': value, 'enabled': True, 'timestampMethod': 'receiveTime', 'label': label}
    if color:
        out['color'] = color
    if dashed:
        out['lineStyle'] = 'dashed'
    return out


def layout(config_path):
    """The layout (a JSON-ready dict) for the study configuration at `config_path`."""
    config = load_config(config_path)
    chain = robots.robot_chain(config.robot)
    n = chain.n
    tau_stall = joint_values('motor.tau_stall', config.motor.tau_stall, n)
    w_noload = joint_values('motor.w_noload', config.motor.w_noload, n)
    shown = Path(config_path).resolve()
    shown = shown.relative_to(REPO) if shown.is_relative_to(REPO) else shown
    marker = {'visible': True}
    three_d = {
        'followTf': chain.base_link,
        'topics': {ROBOT_DESCRIPTION_TOPIC: {'visible': True}, PATH_MARKERS_TOPIC: marker,
                   TIP_MARKERS_TOPIC: marker},
        'transforms': {'labelSize': 0.05, 'axisScale': 0.5},
        'layers': {'grid': {'layerId': 'foxglove.Grid', 'visible': True, 'frameId':
                            chain.base_link, 'size': 4, 'divisions': 8}},
    }
    tip_plot = {
        'paths': [series(f'{TIP_ERROR_TOPIC}.error', 'tip error [m]', '#d62728'),
                  series(f'{TIP_ERROR_TOPIC}.r_p', 'R_p [m]', '#7f7f7f', dashed=True)],
        'showLegend': True, 'xAxisVal': 'timestamp', 'yAxisLabel': 'm', 'minYValue': 0,
    }
    colors = ('#1f77b4', '#2ca02c', '#9467bd', '#8c564b', '#e377c2', '#17becf')
    torque_paths = []
    for i, joint in enumerate(chain.joints):
        color = colors[i % len(colors)]
        torque_paths += [
            series(f'{COMMAND_TOPIC}.data[{i}]', f'tau{i + 1} commanded ({joint}) [N m]', color),
            series(f'{BAND_TOPIC}.upper[{i}]', f'band {joint} upper [N m]', color, dashed=True),
            series(f'{BAND_TOPIC}.lower[{i}]', f'band {joint} lower [N m]', color, dashed=True)]
    torque_plot = {'paths': torque_paths, 'showLegend': True, 'xAxisVal': 'timestamp',
                   'yAxisLabel': 'N m'}
    scripts = {
        'fjr_tip_error': {'name': 'fjr tip error', 'sourceCode': TIP_ERROR_SCRIPT % {
            'tip': TIP_TOPIC, 'desired': TIP_DESIRED_TOPIC, 'output': TIP_ERROR_TOPIC,
            'r_p': float(config.study.r_p), 'config': shown}},
        'fjr_torque_band': {'name': 'fjr torque band', 'sourceCode': BAND_SCRIPT % {
            'states': STATE_TOPIC, 'output': BAND_TOPIC, 'config': shown,
            'tau_stall': json.dumps([float(v) for v in tau_stall]),
            'w_noload': json.dumps([float(v) for v in w_noload]),
            'rotors': json.dumps([f'{j}_rotor' for j in chain.joints])}},
    }
    return {
        'configById': {THREE_D: three_d, TIP_PLOT: tip_plot, TORQUE_PLOT: torque_plot},
        'globalVariables': {},
        'userNodes': scripts,
        'playbackConfig': {'speed': 1.0},
        'layout': {'direction': 'row', 'splitPercentage': 55, 'first': THREE_D,
                   'second': {'direction': 'column', 'splitPercentage': 50,
                              'first': TIP_PLOT, 'second': TORQUE_PLOT}},
    }


def text(config_path=DEFAULT_CONFIG):
    """The layout file's text."""
    return json.dumps(layout(config_path), indent=2) + '\n'


def main(argv=None):
    """Write the layout of --config to --out."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--config', type=Path, default=DEFAULT_CONFIG)
    parser.add_argument('--out', type=Path, default=DEFAULT_OUT)
    args = parser.parse_args(argv)
    args.out.write_text(text(args.config), encoding='utf-8')
    print('wrote', args.out)


if __name__ == '__main__':
    main()
