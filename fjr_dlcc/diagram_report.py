"""The load diagram's report (fjr_dlcc.diagram), from its JSON alone.

payload_diagram.md    per grid point and method: DLCC (binding) / coefficient DLCC, and the
                      static capacity there
payload_diagram.png   in the vendors' style: the payload's radial offset across, its axial
                      offset up [mm], the DLCC's contours labelled in kg, each grid point marked
                      by what binds, the static capacity's contours dashed; a line chart when
                      one offset takes a single value
"""

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from fjr_dlcc.report_format import DASH, METHOD_COLORS, image, kg, save, table
from fjr_dlcc.tradeoff_report import BINDING_MARKERS, BINDING_NOTE
from fjr_sim import files

MM = 1e3  # offsets drawn in mm, as the vendors draw them
LEVELS = 7  # contour levels per panel


def _grid_values(diagram, value):
    """Array (axial × radial) of value(point) over the grid; None as nan."""
    grid = diagram['grid']
    out = np.full((len(grid['axial_m']), len(grid['radial_m'])), math.nan)
    for point in diagram['points'].values():
        i = grid['axial_m'].index(point['axial_m'])
        j = grid['radial_m'].index(point['radial_m'])
        v = value(point)
        out[i, j] = math.nan if v is None else v
    return out


def _dlcc(method):
    return lambda point: point['methods'][method]['search_dlcc_kg']


def _static(point):
    return point['static_capacity']['kg']


def _levels(values):
    finite = values[np.isfinite(values)]
    if finite.size == 0 or float(np.ptp(finite)) == 0.0:
        return None
    return np.linspace(float(finite.min()), float(finite.max()), LEVELS)


def _contour_panel(ax, diagram, method):
    grid = diagram['grid']
    radial = np.asarray(grid['radial_m']) * MM
    axial = np.asarray(grid['axial_m']) * MM
    dlcc = _grid_values(diagram, _dlcc(method))
    levels = _levels(dlcc)
    if levels is not None:
        ax.contourf(radial, axial, dlcc, levels=levels, cmap='Blues', alpha=0.35)
        lines = ax.contour(radial, axial, dlcc, levels=levels, colors='tab:blue',
                           linewidths=1.1)
        ax.clabel(lines, fmt='%.2f kg', fontsize=7)
    static = _grid_values(diagram, _static)
    static_levels = _levels(static)
    if static_levels is not None:
        lines = ax.contour(radial, axial, static, levels=static_levels, colors='tab:gray',
                           linestyles='--', linewidths=0.9)
        ax.clabel(lines, fmt='%.2f kg', fontsize=6)
    for point in diagram['points'].values():
        entry = point['methods'][method]
        ax.plot(point['radial_m'] * MM, point['axial_m'] * MM,
                BINDING_MARKERS.get(entry['binding']), color='black', ms=5, mfc='white')
        ax.annotate(kg(entry['search_dlcc_kg'], 2), (point['radial_m'] * MM,
                                                     point['axial_m'] * MM),
                    textcoords='offset points', xytext=(4, 3), fontsize=6)
    for values, limits in ((radial, ax.set_xlim), (axial, ax.set_ylim)):
        pad = 0.08 * float(np.ptp(values))  # room for the edge points' markers and labels
        limits(float(values.min()) - pad, float(values.max()) + pad)
    ax.set_xlabel(f"radial offset along {diagram['tip_frame']} {grid['radial_axis']} [mm]")
    ax.set_ylabel(f"axial offset along {diagram['tip_frame']} {grid['axial_axis']} [mm]")
    static_note = ('static capacity dashed' if static_levels is not None else
                   'no static limit' if np.all(np.isnan(static)) else 'static capacity uniform')
    ax.set_title(f'{method}: DLCC contours [kg] ({static_note})', fontsize=9)
    ax.grid(alpha=0.3)


def _line_panel(ax, diagram, method):
    grid = diagram['grid']
    along_radial = len(grid['radial_m']) > 1
    key = 'radial_m' if along_radial else 'axial_m'
    points = sorted(diagram['points'].values(), key=lambda p: p[key])
    xs = [p[key] * MM for p in points]
    color = METHOD_COLORS.get(method, 'tab:blue')
    dlcc = [math.nan if p['methods'][method]['search_dlcc_kg'] is None
            else p['methods'][method]['search_dlcc_kg'] for p in points]
    ax.plot(xs, dlcc, '-', color=color, lw=1.2, label=f'{method} DLCC')
    for x, y, p in zip(xs, dlcc, points):
        ax.plot(x, y, BINDING_MARKERS.get(p['methods'][method]['binding']), color=color, ms=6)
    static = [math.nan if _static(p) is None else _static(p) for p in points]
    if any(np.isfinite(static)):
        ax.plot(xs, static, '--', color='tab:gray', lw=1.0, label='static capacity')
    axis = grid['radial_axis'] if along_radial else grid['axial_axis']
    other = grid['axial_m'][0] if along_radial else grid['radial_m'][0]
    ax.set_xlabel(f"{'radial' if along_radial else 'axial'} offset along "
                  f"{diagram['tip_frame']} {axis} [mm] (the other offset {other * MM:g} mm)")
    ax.set_ylabel('payload [kg]')
    ax.set_title(f'{method}: DLCC against the centre of mass', fontsize=9)
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def plot_diagram(diagram, path):
    """The load diagram: a panel per method (contours, or a line when one offset is fixed)."""
    methods = diagram['methods']
    grid = diagram['grid']
    contour = len(grid['axial_m']) > 1 and len(grid['radial_m']) > 1
    columns = min(2, len(methods))
    rows = math.ceil(len(methods) / columns)
    fig, axes = plt.subplots(rows, columns, figsize=(6.0 * columns, 4.6 * rows), squeeze=False)
    for ax, method in zip(axes.flat, methods):
        (_contour_panel if contour else _line_panel)(ax, diagram, method)
    for ax in list(axes.flat)[len(methods):]:
        ax.set_visible(False)
    fig.suptitle(f'load diagram: DLCC against the payload centre of mass\n{BINDING_NOTE}',
                 fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.93 if rows == 1 else 0.95))
    return save(fig, path)


def write_diagram_report(diagram, out):
    """Write out/payload_diagram.md and out/payload_diagram.png; returns the markdown's path."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plot_diagram(diagram, out / 'payload_diagram.png')
    grid, methods = diagram['grid'], diagram['methods']
    robust = any('robust_dlcc_kg' in e for p in diagram['points'].values()
                 for e in p['methods'].values())
    rows = []
    for point in diagram['points'].values():
        row = [f"{point['axial_m'] * MM:g}", f"{point['radial_m'] * MM:g}"]
        for m in methods:
            e = point['methods'][m]
            row.append(f"{kg(e['search_dlcc_kg'])} ({e['binding'] or DASH}) / "
                       f"{kg(e['coefficient_dlcc_kg'])}"
                       + (f" / {kg(e['robust_dlcc_kg'])}" if robust else ''))
        row.append(kg(point['static_capacity']['kg']))
        rows.append(row)
    headers = ([f"axial {grid['axial_axis']} [mm]", f"radial {grid['radial_axis']} [mm]"]
               + [f'{m} [kg]' for m in methods] + ['static [kg]'])
    lines = ['# Load diagram', '',
             f"The DLCC with the payload's centre of mass at each grid point in "
             f"`{diagram['tip_frame']}` (axial offset along its {grid['axial_axis']} axis, "
             f"radial along its {grid['radial_axis']} axis; the third coordinate and the radii "
             'of gyration as configured). Each cell: search DLCC (binding constraint) / '
             'coefficient-method DLCC' + (' / robust DLCC' if robust else '') + ' [kg]. '
             'Static: the payload held still at every pose of the path with the stall torques '
             '(— where its weight loads no joint).', '',
             *table(headers, rows, 'rr' + 'r' * len(methods) + 'r'), '',
             image('load diagram', 'payload_diagram.png'), '']
    path = out / 'payload_diagram.md'
    files.write_text(path, '\n'.join(lines))
    return path
