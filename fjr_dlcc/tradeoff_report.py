"""Reports of the trade-off studies (fjr_dlcc.tradeoffs), from their JSON alone.

sweep.md           DLCC and the tip error at the DLCC against the pole (sweep.json)
optimal_poles.md   the DLCC-optimal pole per controller against the default one
duration.md        DLCC against path duration, and the shortest duration carrying a payload
"""

import math
from pathlib import Path

import matplotlib.pyplot as plt

from fjr_dlcc.report_format import DASH, METHOD_COLORS, image, kg, number, save, table
from fjr_sim import files

BINDING_MARKERS = {'actuator': '^', 'accuracy': 'o', None: 's'}
BINDING_NOTE = 'markers: ▲ actuator binds, ● accuracy binds, ■ no failure up to the maximum'


def _mm(value):
    return DASH if value is None else f'{value * 1e3:.3f}'


def _methods(studies):
    first = next(iter(studies.values()), {})
    return list(first)


def _curve(ax, xs, entries, method, key='search_dlcc_kg', binding='binding', dashed=False,
           label=None):
    """One method's DLCC against x, each point marked by what binds there."""
    color = METHOD_COLORS.get(method, 'tab:gray')
    ys = [math.nan if e[key] is None else e[key] for e in entries]
    ax.plot(xs, ys, '--' if dashed else '-', color=color, lw=1.2, alpha=0.8,
            label=label or method)
    for x, y, e in zip(xs, ys, entries):
        ax.plot(x, y, BINDING_MARKERS.get(e.get(binding)), color=color, ms=6,
                mfc='white' if dashed else color)


def _finish(fig, ax, xlabel, ylabel, title, path):
    """Label, grid and legend a one-panel figure, then save it to `path`."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc='best')
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.12, top=0.92)
    return save(fig, path)


def plot_sweep(sweep, path):
    """DLCC (and robust DLCC) and the tip error at the DLCC against the pole, per method."""
    poles = list(sweep['poles'])
    keys = [f'{p:g}' for p in poles]
    methods = _methods(sweep['studies'])
    fig, (ax_m, ax_e) = plt.subplots(1, 2, figsize=(12.0, 4.6))
    for method in methods:
        entries = [sweep['studies'][k][method] for k in keys]
        _curve(ax_m, poles, entries, method)
        if 'robust_dlcc_kg' in entries[0]:
            _curve(ax_m, poles, entries, method, 'robust_dlcc_kg', 'robust_binding', True,
                   f'{method} robust')
        errors = [math.nan if e['max_tip_error_at_dlcc_m'] is None
                  else e['max_tip_error_at_dlcc_m'] * 1e3 for e in entries]
        ax_e.plot(poles, errors, '-', marker='o', ms=4, color=METHOD_COLORS.get(method),
                  label=method)
    ax_e.axhline(sweep['r_p'] * 1e3, color='black', ls=':',
                 label=f"R_p = {sweep['r_p'] * 1e3:g} mm")
    for ax in (ax_m, ax_e):
        ax.set_xlabel('closed-loop pole [1/s] (every pole of the controller there)')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc='best')
    ax_m.set_ylabel('DLCC [kg]')
    ax_m.set_title(f'DLCC against pole ({BINDING_NOTE})', fontsize=8)
    ax_e.set_yscale('log')
    ax_e.set_ylabel('largest tip error at the DLCC [mm]')
    ax_e.set_title('tip error left at the DLCC: near R_p where accuracy binds', fontsize=9)
    fig.subplots_adjust(left=0.07, right=0.99, bottom=0.12, top=0.92, wspace=0.22)
    return save(fig, path)


def write_sweep_report(sweep, out):
    """Write out/sweep.md and out/sweep_dlcc_vs_pole.png; returns the path of sweep.md."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    keys = [f'{p:g}' for p in sweep['poles']]
    methods = _methods(sweep['studies'])
    plot_sweep(sweep, out / 'sweep_dlcc_vs_pole.png')
    headers = ['pole [1/s]'] + [f'{m} [kg]' for m in methods] + ['report']
    rows, error_rows = [], []
    robust = any('robust_dlcc_kg' in e for k in keys for e in sweep['studies'][k].values())
    for key in keys:
        row, error_row = [key], [key]
        for m in methods:
            e = sweep['studies'][key][m]
            row.append(f"{kg(e['search_dlcc_kg'])} ({e['binding'] or DASH}) / "
                       f"{kg(e['coefficient_dlcc_kg'])}")
            error_row.append(f"{_mm(e['max_tip_error_at_dlcc_m'])} / "
                             f"{number(e['max_utilization_at_dlcc'], '.4f')}"
                             + (f" / {kg(e['robust_dlcc_kg'])} ({e['robust_binding'] or DASH})"
                                if robust else ''))
        row.append(f'[report](poles_{key}/report.md)')
        rows.append(row)
        error_rows.append(error_row)
    robust_text = ' / robust DLCC [kg] (what binds on the worst draw)' if robust else ''
    lines = ['# DLCC against pole location', '',
             'Each cell: search DLCC (binding constraint) / coefficient-method DLCC, in kg. '
             'Every closed-loop pole of the feedback controllers is placed at the location '
             'shown; the feedforward baseline has no feedback and does not depend on it.', '',
             *table(headers, rows, 'r' + 'r' * len(methods) + 'l'), '',
             '## At the DLCC', '',
             'Each cell: largest tip error on the trial at the DLCC [mm] / its largest torque '
             f"utilization [-]{robust_text}"
             f". R_p = {sweep['r_p'] * 1e3:g} mm: slow poles leave error (accuracy binds, the "
             'error sits at R_p), fast poles ask for torque (actuator binds, utilization 1).', '',
             *table(['pole [1/s]'] + [f'{m}' for m in methods], error_rows,
                    'r' + 'r' * len(methods)), '',
             image('DLCC and tip error against pole location', 'sweep_dlcc_vs_pole.png'), '']
    notes = []
    for key in keys:
        for m in methods:
            e = sweep['studies'][key][m]
            if e['search_dlcc_kg'] == 0.0 and e['binding'] is not None:
                notes.append(f'pole {key}: `{m}` carries no payload: it fails ({e["binding"]}) '
                             'at no load or within the tolerance above it.')
    if 'feedforward' in methods and len(
            {sweep['studies'][k]['feedforward']['search_dlcc_kg'] for k in keys}) > 1:
        notes.append('the feedforward DLCC differs between pole locations, which it should not '
                     '(it has no poles).')
    if notes:
        lines += ['Notes:', '', *(f'- {n}' for n in notes), '']
    path = out / 'sweep.md'
    files.write_text(path, '\n'.join(lines))
    return path


def plot_optimal_poles(optimal, path):
    """Each method's DLCC at every pole the optimizer evaluated, the optimum starred."""
    fig, ax = plt.subplots(figsize=(8.0, 4.5))
    for method, m in optimal['methods'].items():
        key = 'robust_dlcc_kg' if m['robust'] else 'search_dlcc_kg'
        binding = 'robust_binding' if m['robust'] else 'binding'
        points = m['evaluated']
        _curve(ax, [e['pole'] for e in points], points, method, key, binding)
        ax.plot(m['optimal_pole'], m['dlcc_kg'], '*', color=METHOD_COLORS.get(method), ms=16,
                mec='black', label=f"{method} optimum {m['optimal_pole']:.2f} s⁻¹: "
                                   f"{m['dlcc_kg']:.3f} kg")
    robust = any(m['robust'] for m in optimal['methods'].values())
    ylabel = 'robust DLCC [kg]' if robust else 'DLCC [kg]'
    return _finish(fig, ax, 'closed-loop pole [1/s]', ylabel,
                   f'DLCC at the poles evaluated ({BINDING_NOTE})', path)


def write_optimal_poles_report(optimal, out):
    """Write out/optimal_poles.md and out/optimal_poles.png; returns the path of the markdown."""
    out = Path(out)
    plot_optimal_poles(optimal, out / 'optimal_poles.png')
    lo, hi = optimal['bounds']
    rows = []
    for method, m in optimal['methods'].items():
        key = 'robust_dlcc_kg' if m['robust'] else 'search_dlcc_kg'
        default = m['at_default']
        gain = (DASH if default is None or not default[key]
                else f"{100.0 * (m['dlcc_kg'] - default[key]) / default[key]:+.1f} %")
        at = m['at_optimum']
        rows.append([method, f"{m['optimal_pole']:.3f}", kg(m['dlcc_kg']),
                     at['robust_binding' if m['robust'] else 'binding'] or DASH,
                     _mm(at['max_tip_error_at_dlcc_m']),
                     DASH if m['default_pole'] is None else f"{m['default_pole']:g}",
                     DASH if default is None else kg(default[key]), gain,
                     str(len(m['evaluated']))])
    lines = ['# DLCC-optimal poles', '',
             f'For each feedback controller, every pole of its tracking-error dynamics at one '
             f'real value p in [{lo:g}, {hi:g}] s⁻¹; p maximizes the '
             + ('robust DLCC (worst of the draws)' if any(
                 m['robust'] for m in optimal['methods'].values()) else 'DLCC')
             + f": {optimal['grid_points']} poles evenly spaced in log|p|, then scipy's bounded "
             f"Brent search (minimize_scalar, xatol {optimal['xatol']:g} s⁻¹) between the best "
             "grid pole's neighbours. The DLCC is found to the study tolerance, so values within "
             'it are ties (the slower pole is kept).', '',
             *table(['method', 'optimal pole [1/s]', 'DLCC [kg]', 'binding', 'tip error [mm]',
                     'default pole [1/s]', 'DLCC at default [kg]', 'gain', 'poles evaluated'],
                    rows, 'lrrlrrrrr'), '',
             image('DLCC against pole, optimum starred', 'optimal_poles.png'), '']
    path = out / 'optimal_poles.md'
    files.write_text(path, '\n'.join(lines))
    return path


def plot_duration(sweep, path):
    """DLCC (and robust DLCC) against path duration per method; the carried payload dotted."""
    durations = sweep['durations_s']
    keys = [f'{d:g}' for d in durations]
    fig, ax = plt.subplots(figsize=(8.0, 4.5))
    for method in _methods(sweep['studies']):
        entries = [sweep['studies'][k][method] for k in keys]
        _curve(ax, durations, entries, method)
        if 'robust_dlcc_kg' in entries[0]:
            _curve(ax, durations, entries, method, 'robust_dlcc_kg', 'robust_binding', True,
                   f'{method} robust')
    if sweep['carry_kg'] is not None:
        ax.axhline(sweep['carry_kg'], color='black', ls=':', lw=1.0,
                   label=f"payload {sweep['carry_kg']:g} kg")
        for method, s in sweep['shortest'].items():
            if s['duration_s'] is not None:
                ax.axvline(s['duration_s'], color=METHOD_COLORS.get(method), ls=':', lw=0.8)
    return _finish(fig, ax, 'path duration T [s] (same path, time scaled)', 'DLCC [kg]',
                   f'payload against cycle time ({BINDING_NOTE})', path)


def write_duration_report(sweep, out):
    """Write out/duration.md and out/duration_dlcc.png; returns the path of the markdown."""
    out = Path(out)
    plot_duration(sweep, out / 'duration_dlcc.png')
    keys = [f'{d:g}' for d in sweep['durations_s']]
    methods = _methods(sweep['studies'])
    robust = any('robust_dlcc_kg' in e for k in keys for e in sweep['studies'][k].values())
    rows = []
    for key in keys:
        row = [key]
        for m in methods:
            e = sweep['studies'][key][m]
            row.append(f"{kg(e['search_dlcc_kg'])} ({e['binding'] or DASH})"
                       + (f" / {kg(e['robust_dlcc_kg'])}" if robust else ''))
        rows.append(row)
    lines = ['# Payload against path duration', '',
             f"The path of the configuration (T = {sweep['base_duration_s']:g} s) run in T "
             'seconds: the same geometry, x_d(t·T0/T) and y_d(t·T0/T). Each cell: DLCC [kg] '
             '(binding constraint)' + (' / robust DLCC [kg]' if robust else '') + '.', '',
             *table(['T [s]'] + [f'{m}' for m in methods], rows, 'r' + 'r' * len(methods)), '',
             image('DLCC against path duration', 'duration_dlcc.png'), '']
    if sweep['carry_kg'] is not None:
        short = [[m, DASH if s['duration_s'] is None else f"{s['duration_s']:.3f}", s['how']]
                 for m, s in sweep['shortest'].items()]
        lines += [f"## Shortest duration that carries {sweep['carry_kg']:g} kg", '',
                  *table(['method', 'T [s]', 'how'], short, 'lrl'), '']
    path = out / 'duration.md'
    files.write_text(path, '\n'.join(lines))
    return path
