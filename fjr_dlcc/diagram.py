"""Load diagrams: the DLCC against where the payload's centre of mass sits in the tip frame.

Vendors draw them for the static case (KUKA's load diagrams, the UR payload charts): the mass
the arm may carry against the centre of mass's axial offset along the flange axis and its
radial offset from it. fjr draws the dynamic one, for this path and controller:

    python -m fjr_dlcc.study --config config/puma560.yaml --out results/puma_diagram \
        --payload-diagram --axial 0,0.2,3 --radial 0,0.2,3

The grid: `--axial LO,HI,COUNT` [m] along the tip frame's `--axial-axis` (default z, the
flange axis of a ROS tool0 frame), `--radial LO,HI,COUNT` [m] along `--radial-axis` (default x);
one value V is the grid V,V,1. At each point robot.payload_com is set there (its third
coordinate and robot.payload_gyration stay the config's) and the whole study runs: every method
by search and the coefficient method (and the robust draws), each (point, method) a search task
on the study's executor (fjr_dlcc.parallel), as the pole sweep. Beside each point the static
capacity there (fjr_dlcc.static_capacity). Writes out/payload_diagram.json, .md and the chart
(fjr_dlcc.diagram_report). The folder's fingerprint names the grid (kind 'payload diagram …').
"""

from dataclasses import dataclass, replace
import json
import math
from pathlib import Path

import numpy as np

from fjr_dlcc import store
from fjr_dlcc.static_capacity import static_capacity
from fjr_dlcc.tradeoffs import point_entry, study_many
from fjr_sim import files
from fjr_sim.params import ConfigError

AXES = ('x', 'y', 'z')
MAX_POINTS = 400  # grid points of one diagram (each a whole study)


@dataclass(frozen=True)
class Grid:
    """The centres of mass a diagram studies: axial × radial offsets [m] along two axes."""

    axial: tuple  # offsets [m] along axial_axis, ascending
    radial: tuple  # offsets [m] along radial_axis, ascending
    axial_axis: str = 'z'
    radial_axis: str = 'x'

    def __post_init__(self):
        for name in ('axial_axis', 'radial_axis'):
            if getattr(self, name) not in AXES:
                raise ConfigError(f'--{name.replace("_", "-")} = {getattr(self, name)!r} is '
                                  'not one of x, y, z')
        if self.axial_axis == self.radial_axis:
            raise ConfigError(f'--axial-axis and --radial-axis are both {self.axial_axis}: '
                              'give two different axes of the tip frame')
        count = len(self.axial) * len(self.radial)
        if count > MAX_POINTS:
            raise ConfigError(f'--axial and --radial give {count} grid points, more than '
                              f'{MAX_POINTS} (each is a whole study): use fewer')

    def com(self, base, axial, radial):
        """`base` (robot.payload_com) with the axial and radial coordinates set [m]."""
        com = list(base)
        com[AXES.index(self.axial_axis)] = float(axial)
        com[AXES.index(self.radial_axis)] = float(radial)
        return tuple(com)

    def points(self):
        """(axial, radial) of every grid point, axial outer, radial inner [m]."""
        return [(a, r) for a in self.axial for r in self.radial]

    def kind(self):
        """The study folder's kind: names the diagram and its grid."""
        return (f'payload diagram axial {self.axial_axis} {_values(self.axial)} radial '
                f'{self.radial_axis} {_values(self.radial)}')


def _values(values):
    return ','.join(f'{v:g}' for v in values)


def offsets(text, option):
    """The offsets [m] of `--axial` / `--radial` 'LO,HI,COUNT' (or one value 'V'), ascending."""
    try:
        values = [float(v) for v in text.split(',')]
    except ValueError:
        raise ConfigError(f'{option} {text}: give LO,HI,COUNT [m, m, -] or one offset [m]'
                          ) from None
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f'{option} {text}: the offsets must be finite')
    if len(values) == 1:
        return (values[0],)
    if len(values) != 3:
        raise ConfigError(f'{option} {text}: give LO,HI,COUNT [m, m, -] or one offset [m]')
    lo, hi, count = values
    if count != int(count) or count < 2 or not lo < hi:
        raise ConfigError(f'{option} {text}: COUNT must be an integer ≥ 2 and LO < HI '
                          '(one offset: give it alone)')
    return tuple(float(v) for v in np.linspace(lo, hi, int(count)))


def point_config(config, grid, axial, radial):
    """`config` with the payload's centre of mass at grid point (axial, radial) [m]."""
    com = grid.com(config.robot.payload_com, axial, radial)
    return replace(config, robot=replace(config.robot, payload_com=com))


def point_key(axial, radial):
    """The JSON key of a grid point, e.g. '0.1,0.05' (axial, radial [m])."""
    return f'{axial:g},{radial:g}'


def run_payload_diagram(config, grid, out, executor=None, show_progress=True, fresh=False):
    """DLCC per method at every grid point; writes out/payload_diagram.{json,md} and the chart.

    Returns the diagram: {'grid', 'r_p', 'methods', 'points': {key: {'axial_m', 'radial_m',
    'com_m', 'static_capacity', 'methods': {method: fjr_dlcc.tradeoffs.point_entry}}}}.
    """
    from fjr_dlcc.diagram_report import write_diagram_report

    out = Path(out)
    points = grid.points()
    configs = [point_config(config, grid, a, r) for a, r in points]
    for cfg in configs:  # a bad path or arm is refused before any trial
        static_capacity(cfg)
    with store.claim(out, config, fresh, kind=grid.kind()):
        results = study_many(configs, executor, show_progress, desc='payload diagram')
        diagram = {'grid': {'axial_axis': grid.axial_axis, 'radial_axis': grid.radial_axis,
                            'axial_m': list(grid.axial), 'radial_m': list(grid.radial)},
                   'tip_frame': config.robot.tip_frame, 'r_p': config.study.r_p,
                   'methods': list(config.study.methods), 'points': {}}
        for (a, r), cfg, (nominal, draws) in zip(points, configs, results):
            diagram['points'][point_key(a, r)] = {
                'axial_m': a, 'radial_m': r, 'com_m': list(cfg.robot.payload_com),
                'static_capacity': static_capacity(cfg).as_dict(),
                'methods': {res.method: point_entry(res, draws.get(res.method))
                            for res in nominal}}
        files.write_text(out / 'payload_diagram.json', json.dumps(diagram, indent=2) + '\n')
        write_diagram_report(diagram, out)
        return diagram
