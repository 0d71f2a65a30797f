"""Command line of the in-process study (`python -m fjr_dlcc.study`) and its trade-off options."""

import argparse
from dataclasses import replace
import logging
from pathlib import Path
import sys

from fjr_controller.trial import (
    add_controller_options,
    add_truth_options,
    apply_overrides,
    attach_number_lists,
    floats,
)
from fjr_dlcc import diagram, parallel, study, tradeoffs
from fjr_sim.compiled import check_cache_dir
from fjr_sim.controller_spec import METHODS
from fjr_sim.params import ConfigError, load_config
from fjr_sim.path import PathError
from fjr_sim.truth import draw_config

DIAGRAM_AXIAL = DIAGRAM_RADIAL = '0,0.2,3'  # [m, m, -]
DEFAULTS = {'axial': DIAGRAM_AXIAL, 'radial': DIAGRAM_RADIAL, 'axial_axis': 'z',
            'radial_axis': 'x'}


def names(text):
    """Argparse type of a comma-separated list of controller names."""
    values = tuple(v.strip() for v in text.split(','))
    unknown = [v for v in values if v not in METHODS]
    if unknown:
        raise argparse.ArgumentTypeError(
            f'unknown method(s) {", ".join(unknown)}; known: {", ".join(METHODS)}')
    return values


def parser():
    """The study's argument parser."""
    p = argparse.ArgumentParser(prog='python -m fjr_dlcc.study', description=study.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--config', required=True, action='append',
                   help='ROS 2 parameters YAML (config/paper.yaml); again: overrides on top')
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--methods', type=names, help='comma-separated controllers to study')
    p.add_argument('--draws', type=int, help='robust draws (overrides robust.draws)')
    p.add_argument('--workers', type=int,
                   help=f'Dask LocalCluster size, at most the {parallel.cores()} cores here '
                        '(the default); 1: serial, in this process')
    p.add_argument('--scheduler', help='address of an existing Dask scheduler to use instead')
    p.add_argument('--fresh', action='store_true',
                   help="remove this folder's earlier study outputs and start over")
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    tradeoff = p.add_mutually_exclusive_group()
    tradeoff.add_argument(
        '--sweep-poles', type=floats,
        help='pole sweep: comma-separated pole locations [1/s], e.g. -5,-10,-20,-40')
    tradeoff.add_argument('--optimize-poles', type=floats, nargs='?',
                   const=tradeoffs.POLE_BOUNDS, metavar='LO,HI',
                   help='DLCC-optimal pole per feedback controller in [LO, HI] [1/s] '
                        f'(default {tradeoffs.POLE_BOUNDS[0]:g},{tradeoffs.POLE_BOUNDS[1]:g})')
    tradeoff.add_argument('--sweep-duration', type=floats, metavar='T1,T2,…',
                   help='DLCC against path duration [s], e.g. 3,4,5,6,8,10')
    p.add_argument('--carry', type=float,
                   help='with --sweep-duration: shortest duration that carries this payload [kg]')
    tradeoff.add_argument('--payload-diagram', action='store_true',
                          help="load diagram: the DLCC with the payload's centre of mass at "
                               'each point of the --axial × --radial grid in the tip frame')
    p.add_argument('--axial', default=DIAGRAM_AXIAL, metavar='LO,HI,COUNT',
                   help='with --payload-diagram: axial offsets [m] along --axial-axis, or one '
                        f'value (default {DIAGRAM_AXIAL})')
    p.add_argument('--radial', default=DIAGRAM_RADIAL, metavar='LO,HI,COUNT',
                   help='with --payload-diagram: radial offsets [m] along --radial-axis, or one '
                        f'value (default {DIAGRAM_RADIAL})')
    p.add_argument('--axial-axis', default='z', choices=diagram.AXES,
                   help='with --payload-diagram: the tip frame axis of the axial offset '
                        '(default z, the flange axis)')
    p.add_argument('--radial-axis', default='x', choices=diagram.AXES,
                   help='with --payload-diagram: the tip frame axis of the radial offset '
                        '(default x)')
    add_controller_options(p)
    add_truth_options(p)
    return p


def configure(args):
    """The Config of the command line: files, then controller options, methods, draws."""
    config = apply_overrides(load_config(*args.config), args)
    changes = {}
    if args.methods:
        changes['methods'] = args.methods
    if changes:
        config = replace(config, study=replace(config.study, **changes))
    if args.draws is not None:
        config = replace(config, robust=replace(config.robust, draws=args.draws))
    if args.draw is not None:  # one draw's truth, studied as the nominal one
        config = draw_config(config, args.draw)
        config = replace(config, robust=replace(config.robust, draws=0))
    if args.carry is not None and not args.sweep_duration:
        raise ConfigError('--carry needs --sweep-duration (the durations to search between)')
    if args.optimize_poles is not None and len(args.optimize_poles) != 2:
        raise ConfigError('--optimize-poles takes two poles LO,HI [1/s], e.g. -40,-2')
    grid_options = [f'--{name.replace("_", "-")}' for name in (
        'axial', 'radial', 'axial_axis', 'radial_axis') if getattr(args, name) != DEFAULTS[name]]
    if grid_options and not args.payload_diagram:
        raise ConfigError(f'{", ".join(grid_options)} need(s) --payload-diagram')
    return config


def diagram_grid(args):
    """The load diagram's Grid of the command line."""
    return diagram.Grid(diagram.offsets(args.axial, '--axial'),
                        diagram.offsets(args.radial, '--radial'), args.axial_axis,
                        args.radial_axis)


def main(argv=None):
    """Run the study (or the trade-off studies asked for); exit code 0, 2 on bad input."""
    args = parser().parse_args(attach_number_lists(argv))
    logging.basicConfig(level=logging.INFO, format='%(message)s')
    try:
        config = configure(args)
        grid = diagram_grid(args) if args.payload_diagram else None
        check_cache_dir()  # one clear error, before any worker starts
        executor = parallel.executor(args.workers, args.scheduler)
    except (ConfigError, PathError, OSError, ValueError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    show = not args.no_progress
    out = Path(args.out)
    try:
        if args.sweep_poles:
            tradeoffs.run_pole_sweep(config, args.sweep_poles, out, executor, show, args.fresh)
            report = 'sweep.md'
        elif args.optimize_poles:
            tradeoffs.run_optimal_poles(config, tuple(args.optimize_poles), out, executor, show,
                                        args.fresh)
            report = 'optimal_poles.md'
        elif grid is not None:
            diagram.run_payload_diagram(config, grid, out, executor, show, args.fresh)
            report = 'payload_diagram.md'
        elif args.sweep_duration:
            tradeoffs.run_duration_sweep(config, args.sweep_duration, out, args.carry, executor,
                                         show, args.fresh)
            report = 'duration.md'
        else:
            summary = study.run_and_report(config, out, show_progress=show, executor=executor,
                                           fresh=args.fresh)
            study.print_table(summary)
            report = 'report.md'
    except (ConfigError, PathError, OSError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    finally:
        executor.close()
    print(f'report: {out / report}')
    return 0
