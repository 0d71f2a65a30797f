"""The DLCC study report: report.md with its plots.

`write_report(summary, results, out)` writes out/report.md and beside it, per method:

    <method>_path.png         desired vs actual tip path at the DLCC and at the first failure
                              (paper Figs. 4 and 6; deviation magnified by a stated factor): in
                              the x–y plane for a tip that stays in one, else its x–y, x–z and
                              y–z projections; the tip error against time with R_p, and the
                              orientation error (reported, not a constraint)
    <method>_torque.png       commanded torques against the motor band u⁺/u⁻ at the recorded
                              rotor speeds, at no load, at the DLCC and at the first failure
                              (paper Fig. 5, eq. 9)
    <method>_constraints.png  max tip error and max utilization of every trial against payload

and dlcc_by_method.png (search, coefficient method and the paper's figures side by side).
With robust draws, report.md also gets the robust section (fjr_dlcc.robust_report).
Every number in the markdown comes from the summary; the plots come from the recorded trials.
"""

import math
from pathlib import Path

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt
import numpy as np

from fjr_dlcc.report_format import (
    DASH,
    as_list,
    coef,
    image,
    kg,
    number,
    percent,
    percent_text,
    save,
    table,
)
from fjr_dlcc.robust_report import robust_section
from fjr_sim import files
from fjr_sim.coordinates import ANGLES, COORDINATES
from fjr_sim.motor_band import band
from fjr_sim.params import UNCERTAIN
from fjr_sim.state import rotor_speeds

PASS_COLOR, FAIL_COLOR = 'tab:green', 'tab:red'
DLCC_COLOR, FAILURE_COLOR = 'tab:blue', 'tab:red'


def _margin(search_entry):
    """Margin left at the DLCC on the binding constraint, in its unit."""
    margin = search_entry['margin']
    if margin is None:
        return DASH
    if search_entry['binding'] == 'accuracy':
        return f'{margin * 1e3:.4f} mm'
    return f'{margin:.2e}'


def _binding(entry):
    """'actuator, joint 1, t = 5.000 s' or 'accuracy (tip), t = 4.498 s'."""
    if entry.get('binding') is None:
        return DASH
    where = f"joint {entry['joint']}" if entry['binding'] == 'actuator' else 'tip'
    return f"{entry['binding']}, {where}, t = {entry['time_s']:.3f} s"


def _polynomial(coefficients, unit='m'):
    terms = []
    for power, c in enumerate(coefficients):
        if c == 0.0 and len(coefficients) > 1:
            continue
        sign = '−' if c < 0 else '+'
        body = f'{abs(c):g}' + ('' if power == 0 else '·t' if power == 1 else f'·t^{power}')
        terms.append((sign, body))
    if not terms:
        return f'0 {unit}'
    first_sign, first = terms[0]
    text = ('−' if first_sign == '−' else '') + first
    for sign, body in terms[1:]:
        text += f' {sign} {body}'
    return f'{text} [{unit}]'


# ---------------------------------------------------------------------------------------------
# Plots


def _magnification(deviation, scale):
    """A 1-2-5 factor (≥ 1) that makes the largest deviation [m] about 15 % of `scale` [m]."""
    if not np.isfinite(deviation) or deviation <= 0.0:
        return 1.0
    wanted = 0.15 * scale / deviation
    if wanted < 1.0:
        return 1.0
    decade = 10.0 ** math.floor(math.log10(wanted))
    return max(f * decade for f in (1.0, 2.0, 5.0) if f * decade <= wanted)


def _length_unit(value):
    """(factor, unit) to show lengths of the order of `value` [m] with readable numbers."""
    if not np.isfinite(value) or value >= 1e-4:
        return 1e3, 'mm'
    if value >= 1e-7:
        return 1e6, 'µm'
    return 1e9, 'nm'


def _finite_max(values):
    finite = np.asarray(values, dtype=float)
    finite = finite[np.isfinite(finite)]
    return float(np.max(finite)) if finite.size else math.nan


def _verdict_text(record):
    """'pass', 'fail: accuracy', 'fail: actuator' or 'diverged'."""
    if record.passed:
        return 'pass'
    if record.verdict.diverged:
        return 'diverged'
    return f'fail: {record.verdict.binding.name}'


def _trial_label(kind, record):
    return f'{kind} {record.payload:.4f} kg ({_verdict_text(record)})'


_SUPERSCRIPT = str.maketrans('-0123456789', '⁻⁰¹²³⁴⁵⁶⁷⁸⁹')


def _factor_text(factor):
    """'20' or '2·10⁶'."""
    if factor < 1e4:
        return f'{factor:g}'
    exponent = math.floor(math.log10(factor))
    mantissa = factor / 10.0 ** exponent
    head = '' if round(mantissa, 6) == 1.0 else f'{mantissa:g}·'
    return f'{head}10{str(exponent).translate(_SUPERSCRIPT)}'


PLANE_TOLERANCE = 1e-9  # tips whose z varies less than this [m] move in the x–y plane
PROJECTIONS = ((0, 1), (0, 2), (1, 2))  # x–y, x–z, y–z
AXIS_NAMES = 'xyz'


def _angle_unit(value):
    """(factor, unit) to show angles of the order of `value` [rad] with readable numbers."""
    if not np.isfinite(value) or value >= 0.1:
        return 1.0, 'rad'
    if value >= 1e-4:
        return 1e3, 'mrad'
    if value >= 1e-7:
        return 1e6, 'µrad'
    return 1e9, 'nrad'


def _in_plane(shown):
    """The z [m] of the desired and actual tips if it is one value throughout, else None."""
    zs = np.concatenate([np.concatenate([rec.trial.tip_d[:, 2], rec.trial.tip[:, 2]])
                         for _, rec, _, _ in shown])
    zs = zs[np.isfinite(zs)]
    if zs.size and np.ptp(zs) <= PLANE_TOLERANCE:
        return float(zs[0])
    return None


def _projection(ax, shown, gain, axes, t_end, legend):
    """The desired tip path and the magnified actual ones on the plane of `axes` (i, j)."""
    i, j = axes
    tip_d = shown[0][1].trial.tip_d[:, axes]
    ax.plot(tip_d[:, 0], tip_d[:, 1], color='black', lw=3.0, alpha=0.3, label='desired')
    for kind, rec, color, ls in shown:
        tr = rec.trial
        magnified = (tr.tip_d + gain * (tr.tip - tr.tip_d))[:, axes]
        ax.plot(magnified[:, 0], magnified[:, 1], color=color, lw=1.1, ls=ls,
                label=_trial_label(kind, rec))
    ax.plot(*tip_d[0], 'o', color='black', ms=4)
    ax.annotate('t = 0', tip_d[0], textcoords='offset points', xytext=(-8, 8), fontsize=8,
                ha='right')
    ax.plot(*tip_d[-1], 's', color='black', ms=4)
    ax.annotate(f't = {t_end:g} s', tip_d[-1], textcoords='offset points', xytext=(6, 6),
                fontsize=8)
    ax.set_aspect('equal', adjustable='datalim')
    ax.set_xlabel(f'{AXIS_NAMES[i]} [m]')
    ax.set_ylabel(f'{AXIS_NAMES[j]} [m]')
    if legend:
        ax.legend(fontsize=8, loc='best')
    ax.grid(alpha=0.3)


def _error_panel(ax, shown, values, worst, unit_of, title):
    """Each shown trial's error against time (▼ its largest), in the unit `unit_of(worst)`."""
    factor, unit = unit_of(worst)
    for kind, rec, color, ls in shown:
        tr = rec.trial
        v = getattr(tr, values)
        ax.plot(tr.t, v * factor, color=color, lw=1.1, ls=ls, label=_trial_label(kind, rec))
        finite = np.where(np.isfinite(v), v, -np.inf)
        if finite.size and np.isfinite(np.max(finite)):
            k = int(np.argmax(finite))
            ax.plot(tr.t[k], v[k] * factor, 'v', color=color, ms=6)
    ax.set_xlabel('t [s]')
    ax.set_ylim(bottom=0.0)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    return factor, unit


def plot_path(result, r_p, path):
    """Paper Figs. 4/6: desired and actual tip path, and the tip and orientation errors.

    A tip that stays in one x–y plane is drawn in it (the plane's z in the title); one that
    leaves it, in its three projections x–y, x–z and y–z. The deviation from the desired point
    is drawn magnified. Returns the factor used and the view, as text.
    """
    s = result.search
    shown = [(kind, rec, color, ls) for kind, rec, color, ls in (
        ('DLCC', s.passing, DLCC_COLOR, '-'), ('first failure', s.failing, FAILURE_COLOR, '--'))
        if rec is not None]
    tip_d = shown[0][1].trial.tip_d
    scale = float(np.linalg.norm(np.ptp(tip_d, axis=0))) or 1.0
    worst = max(_finite_max(rec.trial.tip_error) for _, rec, _, _ in shown)
    turned = max(_finite_max(rec.trial.orientation_error) for _, rec, _, _ in shown)
    gain = _magnification(worst, scale)
    z = _in_plane(shown)
    t_end = result.records[0].trial.t[-1]
    if z is not None:
        fig = plt.figure(figsize=(12.0, 5.6))
        grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.25), hspace=0.45)
        projections = [(fig.add_subplot(grid[:, 0]), PROJECTIONS[0])]
        ax_err, ax_rot = fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1])
        where = f'in the x–y plane (z = {z:.6g} m throughout)'
    else:
        fig = plt.figure(figsize=(14.0, 9.0))
        grid = fig.add_gridspec(2, 6, height_ratios=(1.1, 1.0), hspace=0.35, wspace=0.6)
        projections = [(fig.add_subplot(grid[0, 2 * i:2 * i + 2]), axes)
                       for i, axes in enumerate(PROJECTIONS)]
        ax_err, ax_rot = fig.add_subplot(grid[1, :3]), fig.add_subplot(grid[1, 3:])
        where = ('in space, in its x–y, x–z and y–z projections (z from '
                 f'{np.min(tip_d[:, 2]):.4g} to {np.max(tip_d[:, 2]):.4g} m)')
    for i, (ax, axes) in enumerate(projections):
        _projection(ax, shown, gain, axes, t_end, legend=(i == 0))
        if len(projections) > 1:
            ax.set_title(f'{AXIS_NAMES[axes[0]]}–{AXIS_NAMES[axes[1]]} projection',
                         fontsize=10)
    what = ('true scale' if gain == 1.0 else
            f'drawn at desired + {_factor_text(gain)}·(actual − desired)')
    if len(projections) == 1:
        projections[0][0].set_title(f'tip path {where},\n{what}', fontsize=10)

    on_scale = worst >= 0.1 * r_p
    factor, unit = _error_panel(ax_err, shown, 'tip_error', r_p if on_scale else worst,
                                _length_unit, 'distance of the tip from the desired point '
                                '(▼ largest)')
    if on_scale:
        ax_err.axhline(r_p * factor, color='black', ls=':', lw=1.2,
                       label=f'R_p = {r_p * 1e3:g} mm')
    else:
        ax_err.text(0.02, 0.96, f'R_p = {r_p * 1e3:g} mm is off scale '
                    f'({r_p / worst:.2g}× the largest error shown)' if worst > 0 else
                    f'R_p = {r_p * 1e3:g} mm', transform=ax_err.transAxes, fontsize=8, va='top')
    ax_err.set_ylabel(f'tip error [{unit}]')
    ax_err.legend(fontsize=8, loc='lower right')
    _, unit = _error_panel(ax_rot, shown, 'orientation_error', turned, _angle_unit,
                           'angle of the tip frame from its desired orientation (reported, not '
                           'a constraint)')
    ax_rot.set_ylabel(f'orientation error [{unit}]')
    title = f'{result.method}: desired and actual tip path {where}'
    if len(projections) > 1:
        title += f'; {what}'
    fig.suptitle(title, fontsize=12)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.08, top=0.88, wspace=0.18)
    save(fig, path)
    return gain, where


def _band(motor, speed):
    """Eq. 9 at `speed` (rows × n) of the summary's motor section (a value or one per joint)."""
    n = speed.shape[1]
    vector = np.concatenate([np.broadcast_to(np.asarray(motor[key], dtype=float), (n,))
                             for key in ('tau_stall', 'w_noload')])
    return band(vector, speed)


def plot_torque(result, motor, no_load, path):
    """Paper Fig. 5: commanded torques against the band u⁻, u⁺ (eq. 9) at the rotor speeds."""
    s = result.search
    columns = [(k, rec) for k, rec in (('no load', no_load), ('DLCC', s.passing),
                                       ('first failure', s.failing)) if rec is not None]
    n = columns[0][1].trial.n
    fig, axes = plt.subplots(n, len(columns), figsize=(max(10.0, 4.2 * len(columns)), 3.0 * n),
                             sharex=True, sharey='row', squeeze=False)
    for col, (kind, rec) in enumerate(columns):
        tr = rec.trial
        lo, hi = _band(motor, rotor_speeds(tr.state))
        for joint in range(n):
            ax = axes[joint, col]
            ax.fill_between(tr.t, lo[:, joint], hi[:, joint], color='tab:blue', alpha=0.08, lw=0)
            ax.plot(tr.t, hi[:, joint], color='tab:blue', lw=0.9, ls='--',
                    label='band u⁺, u⁻ (eq. 9)')
            ax.plot(tr.t, lo[:, joint], color='tab:blue', lw=0.9, ls='--')
            ax.plot(tr.t, tr.tau_cmd[:, joint], color='black', lw=1.1, label='commanded τ')
            clipped = np.abs(tr.tau[:, joint] - tr.tau_cmd[:, joint]) > 1e-12
            if np.any(clipped):
                ax.plot(tr.t, np.where(clipped, tr.tau[:, joint], np.nan), color=FAIL_COLOR,
                        lw=1.6, label='applied, clipped to the band')
            u = tr.joint_utilization[:, joint]
            u = np.where(np.isnan(u), np.inf, u)
            k = int(np.argmax(u))
            over = u[k] > 1.0
            ax.plot(tr.t[k], tr.tau_cmd[k, joint], 'o', ms=6, mfc='none', mew=1.5,
                    color=FAIL_COLOR if over else PASS_COLOR)
            shown = f'{u[k]:.4f}' if np.isfinite(u[k]) else '∞ (not finite)'
            ax.text(0.5, 0.03, f'max utilization {shown} at t = {tr.t[k]:.3f} s',
                    transform=ax.transAxes, ha='center', va='bottom', fontsize=8,
                    color=FAIL_COLOR if over else 'black',
                    bbox={'facecolor': 'white', 'alpha': 0.8, 'edgecolor': 'none', 'pad': 1.5})
            ax.grid(alpha=0.3)
            if col == 0:
                ax.set_ylabel(f'joint {joint + 1} torque [N·m]')
            if joint == 0:
                ax.set_title(f'{kind}: {rec.payload:.4f} kg ({_verdict_text(rec)})', fontsize=10)
            else:
                ax.set_xlabel('t [s]')
    for row in axes:
        lo_y, hi_y = row[0].get_ylim()
        row[0].set_ylim(lo_y - 0.12 * (hi_y - lo_y), hi_y)  # room for the utilization text
    handles = {}
    for ax in axes.flat:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    labels = list(handles)
    fig.legend([handles[x] for x in labels], labels, fontsize=8, loc='upper right', ncol=3,
               bbox_to_anchor=(0.99, 0.925))
    fig.suptitle(f'{result.method}: motor torques against the torque–speed band (eq. 9) at the '
                 'recorded rotor speeds; ○ max utilization', fontsize=11, x=0.01, y=0.985,
                 ha='left')
    width = fig.get_figwidth()
    fig.subplots_adjust(left=0.85 / width, right=1.0 - 0.15 / width, bottom=0.09, top=0.82,
                        wspace=0.08, hspace=0.12)
    return save(fig, path)


def _scatter_constraint(ax, payloads, values, holds, passed, limit, limit_label, log=False):
    """One constraint's worst value per trial against its limit.

    ○ trial passed, □ this constraint holds but the trial failed on the other one (or
    diverged), × violated; off-scale values are drawn at the top (▲) with their value.
    """
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    if log:
        positive = finite[finite > 0.0]
        bottom = min(float(np.min(positive)) / 3.0, limit / 10.0) if positive.size else limit / 1e3
        top = max(limit, float(np.max(finite)) if finite.size else limit) * 3.0
    else:
        bottom = 0.0
        top = max(1.25 * limit, float(np.max(finite)) * 1.08 if finite.size else 0.0)
        top = min(top, 3.0 * limit)
    above = ~np.isfinite(values) | (values > top)
    shown = np.where(above, top / 1.15 if log else top * 0.97, np.maximum(values, bottom))
    kinds = ((passed, PASS_COLOR, 'o', 'trial passed'),
             (holds & ~passed, 'tab:orange', 's', 'holds; trial failed on the other constraint'),
             (~holds, FAIL_COLOR, 'x', 'violated'))
    for sel, color, marker, label in kinds:
        inside = sel & ~above
        ax.plot(payloads[inside], shown[inside], marker, color=color, ms=6, mfc='none', mew=1.3,
                ls='none', label=label)
        if np.any(sel & above):
            ax.plot(payloads[sel & above], shown[sel & above], '^', color=color, ms=7,
                    ls='none')
            for m, v, y in zip(payloads[sel & above], values[sel & above], shown[sel & above]):
                ax.annotate('∞' if not np.isfinite(v) else f'{v:.3g}', (m, y), fontsize=7,
                            textcoords='offset points', xytext=(5, -3))
    ax.axhline(limit, color='black', ls='--', lw=1.0, label=limit_label)
    if log:
        ax.set_yscale('log')
    ax.set_ylim(bottom, top)
    ax.grid(alpha=0.3, which='both' if log else 'major')


def plot_constraints(result, entry, r_p, path):
    """Max tip error and max utilization of every trial of a method against payload."""
    records = result.records
    payloads = np.array([r.payload for r in records])
    passed = np.array([r.passed for r in records])
    errors = np.array([r.verdict.accuracy.worst for r in records]) * 1e3
    utilization = np.array([r.verdict.actuator.worst for r in records])
    accuracy_holds = np.array([r.verdict.accuracy.passed for r in records])
    actuator_holds = np.array([r.verdict.actuator.passed for r in records])
    fig, (ax_e, ax_u) = plt.subplots(1, 2, figsize=(12.0, 4.4), sharex=True)
    finite = errors[np.isfinite(errors) & (errors > 0.0)]
    log = bool(finite.size) and float(np.min(finite)) < r_p * 1e3 / 100.0
    _scatter_constraint(ax_e, payloads, errors, accuracy_holds, passed, r_p * 1e3,
                        f'R_p = {r_p * 1e3:g} mm', log=log)
    _scatter_constraint(ax_u, payloads, utilization, actuator_holds, passed, 1.0,
                        'utilization 1')
    search_dlcc = entry['search']['dlcc_kg']
    coefficient_dlcc = entry['coefficient']['dlcc_kg']
    for ax in (ax_e, ax_u):
        ax.axvline(search_dlcc, color=DLCC_COLOR, lw=1.0,
                   label=f'search DLCC {search_dlcc:.3f} kg')
        if coefficient_dlcc is not None and coefficient_dlcc <= 1.5 * payloads.max():
            ax.axvline(coefficient_dlcc, color='tab:purple', lw=1.0, ls=':',
                       label=f'coefficient DLCC {coefficient_dlcc:.3f} kg')
        ax.set_xlabel('payload [kg]')
    ax_e.set_ylabel('max tip error [mm]' + (' (log scale)' if log else ''))
    ax_u.set_ylabel('max utilization [-]')
    ax_e.set_title('accuracy constraint', fontsize=10)
    ax_u.set_title('actuator constraint', fontsize=10)
    handles = {}
    for ax in (ax_e, ax_u):
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    fig.legend(list(handles.values()), list(handles), fontsize=8, loc='lower center', ncol=4)
    fig.suptitle(f'{result.method}: every trial of the search and the coefficient method',
                 fontsize=12)
    fig.subplots_adjust(left=0.06, right=0.99, bottom=0.27, top=0.86, wspace=0.15)
    return save(fig, path)


def plot_dlcc_by_method(summary, path):
    """Grouped bars: search DLCC, coefficient DLCC and the paper's figure per method."""
    methods = list(summary['controllers'])
    series = [('search', 'tab:blue', [summary['controllers'][m]['search']['dlcc_kg']
                                      for m in methods]),
              ('coefficient (eqs. 12–15)', 'tab:purple',
               [summary['controllers'][m]['coefficient']['dlcc_kg'] for m in methods]),
              ('paper §6', 'tab:gray', [summary['controllers'][m]['paper_dlcc_kg']
                                        for m in methods])]
    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    x = np.arange(len(methods))
    width = 0.27
    for i, (label, color, values) in enumerate(series):
        heights = [math.nan if v is None else v for v in values]
        bars = ax.bar(x + (i - 1) * width, heights, width, label=label, color=color)
        ax.bar_label(bars, labels=[DASH if v is None else f'{v:.2f}' for v in values],
                     fontsize=7, padding=2)
    ax.set_xticks(x, methods)
    ax.set_ylabel('DLCC [kg]')
    ax.set_title('dynamic load carrying capacity by method', fontsize=11)
    ax.legend(fontsize=8)
    ax.grid(axis='y', alpha=0.3)
    ax.margins(y=0.15)
    fig.subplots_adjust(left=0.09, right=0.98, bottom=0.08, top=0.92)
    return save(fig, path)


# ---------------------------------------------------------------------------------------------
# report.md


def _dlcc_table(summary):
    headers = ['method', 'search [kg]', 'binding constraint', 'coefficient [kg]',
               'coef. vs search', 'paper [kg]', 'search vs paper']
    rows = []
    for method, c in summary['controllers'].items():
        s, k, paper = c['search'], c['coefficient'], c['paper_dlcc_kg']
        rows.append([method, kg(s['dlcc_kg']), _binding(s), kg(k['dlcc_kg']),
                     percent(k.get('relative_difference')), kg(paper, 2),
                     DASH if paper is None else percent((s['dlcc_kg'] - paper) / paper)])
    return table(headers, rows, 'lrlrrrr')


def _search_table(summary):
    headers = ['method', 'DLCC [kg]', 'first failure [kg]', 'binding', 'joint', 't [s]',
               'margin at DLCC', 'trials']
    rows = []
    for method, c in summary['controllers'].items():
        s = c['search']
        rows.append([method, kg(s['dlcc_kg'], 5), kg(s['failing_payload_kg'], 5),
                     s['binding'] or DASH, DASH if s['joint'] is None else
                     ('tip' if s['joint'] == 0 else str(s['joint'])),
                     number(s['time_s'], '.3f'), _margin(s), str(len(s['trials']))])
    return table(headers, rows, 'lrrllrrr')


def _coefficient_table(summary):
    headers = ['method', 'c_a (eq. 12)', 'c_p (eq. 13)', 'c (eq. 14)', 'm_load = c·m_ref [kg]',
               'DLCC = m_ref + m_load [kg]', 'binding']
    rows = []
    for method, c in summary['controllers'].items():
        k = c['coefficient']
        if k['dlcc_kg'] is None and k.get('error'):
            rows.append([method, DASH, DASH, DASH, DASH, DASH, 'error (see notes)'])
            continue
        binding = k.get('binding')
        where = (DASH if binding is None else
                 f"{binding}, {'joint ' + str(k['joint']) if binding == 'actuator' else 'tip'}, "
                 f"t = {k['time_s']:.3f} s")
        rows.append([method, coef(k.get('c_actuator')), coef(k.get('c_accuracy')),
                     coef(k.get('c')), kg(k.get('extra_load_kg'), 4), kg(k['dlcc_kg'], 4),
                     where])
    return table(headers, rows, 'lrrrrrl')


def static_text(static):
    """'3.766 kg (joint 1 at t = 3.317 s)' or why the static limit is unbounded."""
    if static['kg'] is None:
        return "unbounded: the payload's weight loads no joint on this path (no gravity)"
    return f"{static['kg']:.3f} kg (joint {static['joint']} at t = {static['time_s']:.3f} s)"


def motion_share(dlcc, static):
    """(DLCC / static capacity, 1 − that: the share of the static capacity the motion costs).

    None for both when the static limit is unbounded or zero.
    """
    if dlcc is None or static['kg'] is None or static['kg'] == 0.0:
        return None, None
    share = dlcc / static['kg']
    return share, 1.0 - share


def _static_section(summary):
    """The static limit beside each method's DLCC, and what the motion costs."""
    static = summary['static_capacity']
    headers = ['method', 'DLCC (search) [kg]', 'static capacity [kg]', 'DLCC / static',
               'the motion costs']
    rows = []
    for method, c in summary['controllers'].items():
        dlcc = c['search']['dlcc_kg']
        share, cost = motion_share(dlcc, static)
        rows.append([method, kg(dlcc), kg(static['kg']),
                     DASH if share is None else f'{100.0 * share:.1f} %',
                     DASH if cost is None else f'{100.0 * cost:.1f} %'])
    return ['### Static limit', '',
            f'Static capacity: {static_text(static)}. The largest payload the arm holds still '
            'at every pose of the desired path with the stall torques and no motion (as '
            "MoveIt's getMaxPayload and the Robotics Toolbox's payload_capacity define it; at "
            'rest the springs carry g(q), so the stiffness does not enter). The motion costs '
            '1 − DLCC / static capacity of it.', '',
            *table(headers, rows, 'lrrrr'), '']


def _notes(summary):
    notes = []
    for method, c in summary['controllers'].items():
        s, k = c['search'], c['coefficient']
        for note in s['notes']:
            flag = '**not monotonic** — ' if note.startswith('non-monotonic') else ''
            notes.append(f'`{method}` search: {flag}{note}.')
        if k.get('error'):
            notes.append(f"`{method}` coefficient method failed: {k['error']}.")
            continue
        if k['dlcc_kg'] is None:
            notes.append(f'`{method}` coefficient method: no peak grows with the payload, so '
                         'eqs. 12–15 give no bound (infinite DLCC).')
            continue
        if k.get('c_accuracy') is None:
            notes.append(f'`{method}` coefficient method: the peak tip error does not grow '
                         f"from 0 to {k['m_ref_kg']:g} kg, so eq. 13 imposes no bound "
                         '(c_p infinite).')
        if k.get('c') is not None and k['c'] < 0.0:
            notes.append(f"`{method}` coefficient method: the reference trial at "
                         f"{k['m_ref_kg']:g} kg already violates the {k['binding']} constraint, "
                         f"so c = {k['c']:.4f} < 0 and eq. 15 extrapolates below m_ref.")
        if s['binding'] is not None and k.get('binding') != s['binding']:
            notes.append(f"`{method}`: the search is bound by {s['binding']} but the coefficient "
                         f"method by {k.get('binding')}.")
        rel = k.get('relative_difference')
        if rel is not None and abs(rel) > 0.02:
            notes.append(f'`{method}`: the coefficient method is {100.0 * rel:+.1f} % off the '
                         'search: torque and deviation do not grow linearly with the payload '
                         'between 0 and m_ref along this path.')
    return notes


def _truth_text(cfg):
    errors = cfg['plant_error']
    shown = [f'{name} {percent_text(errors[name])}' for name in UNCERTAIN
             if any(as_list(errors[name]))]
    return ', '.join(shown) if shown else 'exact'


def _values_text(value, unit, digits='g'):
    values = as_list(value)
    if len(set(values)) == 1:
        return f'{values[0]:{digits}} {unit}'
    return '[' + ', '.join(f'{v:{digits}}' for v in values) + f'] {unit}'


def _robot_text(r):
    springs = f"Jr = {_values_text(r['Jr'], 'kg·m²')}, K = {_values_text(r['K'], 'N·m/rad')}"
    if r.get('urdf'):
        return (f"- robot: {Path(r['urdf']).name}, tip frame `{r['tip_frame']}`, gravity "
                f"({', '.join(f'{g:g}' for g in r['gravity'])}) m/s², " + springs)
    return (f"- robot: l1 = {r['l1']:g} m, l2 = {r['l2']:g} m, m1 = {r['m1']:g} kg, "
            f"m2 = {r['m2']:g} kg, lc1 = {r['lc1']:g} m, lc2 = {r['lc2']:g} m, "
            f"I1 = {r['I1']:.4g} kg·m², I2 = {r['I2']:.4g} kg·m², m_ee = {r['m_ee']:g} kg, "
            + springs)


def payload_text(r):
    """The payload body: '- payload: centre of mass (0, 0, 0.1) m in `tool0`, radii …'."""
    com = ', '.join(f'{v:g}' for v in r['payload_com'])
    radii = as_list(r['payload_gyration'])
    gyration = (f'{radii[0]:g} m' if len(radii) == 1 else
                '(' + ', '.join(f'{v:g}' for v in radii) + ') m')
    return (f"- payload: a body with its centre of mass at ({com}) m in `{r['tip_frame']}`, "
            f'radii of gyration {gyration} about it (inertia payload·diag(r²))')


def _path_text(p):
    if p.get('type', 'cartesian') == 'joint':
        return ('- path: ' + ', '.join(f'{joint}(t) = {_polynomial(c, "rad")}'
                                       for joint, c in p['q'].items())
                + f", T = {p['duration']:g} s")
    points = p.get('waypoints') or {}
    given = [c for c in COORDINATES if (points.get(c) if points else p.get(c))]
    if points:
        shown = [f"t = [{', '.join(f'{v:g}' for v in points['t'])}] s"] + [
            f"{c} = [{', '.join(f'{v:g}' for v in points[c])}] "
            f"{'rad' if c in ANGLES else 'm'}" for c in given]
        text = ('- path: waypoints of the tip frame (a spline of degree 9, at rest at both '
                'ends): ' + '; '.join(shown))
    else:
        text = '- path: ' + ', '.join(
            f"{c}_d(t) = {_polynomial(p[c], 'rad' if c in ANGLES else 'm')}" for c in given)
    text += f", T = {p['duration']:g} s"
    if p.get('seed_q'):
        text += (', numerical inverse kinematics from seed_q = ['
                 + ', '.join(f'{v:g}' for v in p['seed_q']) + '] rad')
    else:
        text += f", elbow {p['elbow']}"
    return text


def _sensing_text(s):
    if not (s['delay_steps'] or s['position_noise'] or s['velocity_noise']
            or s['encoder_resolution']):
        return 'exact and immediate'
    return (f"delay {s['delay_steps']} periods, noise {s['position_noise']:g} rad and "
            f"{s['velocity_noise']:g} rad/s (seed {s['seed']}), encoder resolution "
            f"{s['encoder_resolution']:g} rad")


def _config_section(summary):
    cfg = summary['config']
    r, m, p, ctl, st = (cfg['robot'], cfg['motor'], cfg['path'], cfg['controller'],
                        cfg['study'])
    lines = [
        _robot_text(r),
        f"- motor (eq. 9): tau_stall = {_values_text(m['tau_stall'], 'N·m')}, "
        f"w_noload = {_values_text(m['w_noload'], 'rad/s')}",
        payload_text(r),
        _path_text(p),
        f"- controller: {ctl['rate_hz']:g} Hz zero-order hold, initial state "
        f"`{ctl['initial_state']}`, model payload "
        + ('= true payload' if ctl['model_knows_payload'] else f"{ctl['model_payload']:g} kg"),
        '- true plant against the model: ' + _truth_text(cfg),
        '- sensing: ' + _sensing_text(cfg['sensing']),
    ]
    for method, c in summary['controllers'].items():
        poles = ', '.join(f'{x:g}' for x in c['poles'])
        gains = ', '.join(f'{x:g}' for x in c['gains'])
        lines.append(f'  - `{method}`: ' + (f'poles {poles} s⁻¹ → ' if poles else '')
                     + (f'gains {gains}' if gains else 'no feedback gains'))
    lines.append(
        f"- study: R_p = {st['r_p'] * 1e3:g} mm, tolerance = {st['tolerance'] * 1e3:g} g, "
        f"payload step = {st['payload_step']:g} kg, max payload = {st['max_payload']:g} kg, "
        f"probe steps = {st['probe_steps']}, m_ref = {st['m_ref']:g} kg")
    return lines


def _trials_table(entry):
    headers = ['#', 'payload [kg]', 'purpose', 'verdict', 'max utilization', 'joint',
               'util. at t [s]', 'max tip error [mm]', 'error at t [s]',
               'max orientation error [mrad]']
    rows = []
    for tr in entry['search']['trials']:
        verdict = 'pass' if tr['passed'] else f"FAIL {tr['binding']}"
        if tr['diverged']:
            verdict += ' (diverged)'
        rows.append([str(tr['index']), f"{tr['payload_kg']:.5f}", tr['purpose'], verdict,
                     number(tr['max_utilization'], '.5f') if tr['max_utilization'] is not None
                     else '∞', str(tr['utilization_joint']), f"{tr['utilization_time_s']:.3f}",
                     number(None if tr['max_tip_error_m'] is None
                             else tr['max_tip_error_m'] * 1e3, '.4g'),
                     f"{tr['tip_error_time_s']:.3f}",
                     number(None if tr['max_orientation_error_rad'] is None
                            else tr['max_orientation_error_rad'] * 1e3, '.4g')])
    return table(headers, rows, 'rrllrrrrrr')


def write_report(summary, results, out):
    """Write out/report.md and its PNGs for a study's summary and MethodStudy results.

    Returns the path of report.md.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = summary['config']
    r_p = cfg['study']['r_p']
    by_method = {r.method: r for r in results}
    urdf = cfg['robot'].get('urdf')
    arm = f'elastic-joint arm `{Path(urdf).name}`' if urdf else "paper's planar two-link arm"
    paper = any(c['paper_dlcc_kg'] is not None for c in summary['controllers'].values())
    lines = [f"# DLCC study `{cfg['study']['name']}`", '',
             f"fjr {summary['fjr_version']}. Dynamic load carrying capacity (DLCC) of the "
             f'{arm} along the desired path, by search (trials with '
             "increasing payload, then bisection) and by the paper's load-coefficient method "
             f"(eqs. 12–15, from the 0 kg and m_ref = {cfg['study']['m_ref']:g} kg trials)"
             + (", beside the paper's published figures (§6)." if paper else '.'), '']
    plot_dlcc_by_method(summary, out / 'dlcc_by_method.png')
    lines += ['## DLCC by method', '', *_dlcc_table(summary), '',
              'Search: largest payload that passed, within the tolerance below the first '
              'failure; the binding constraint is the one the first failure violates, where it '
              'is tightest. Coefficient vs search: (coefficient − search) / search. Paper: the '
              'figures published in §6, for a robot whose parameters it does not give '
              '(config/paper.yaml is chosen to reproduce its case study, not tuned to match).',
              '',
              image('DLCC by method', 'dlcc_by_method.png'), '',
              *_static_section(summary),
              '### Search', '', *_search_table(summary), '',
              'Margin at DLCC: limit − worst value of the binding constraint on the trial at the '
              'DLCC (utilization: 1 − max utilization).', '',
              '### Coefficient method (eqs. 12–15)', '', *_coefficient_table(summary), '',
              "Eq. 11 is read as the headroom on the side the torque acts; eq. 15's m_e is the "
              'reference mass, so the capacity is m_ref + c·m_ref.', '']
    lines += robust_section(summary, out)
    notes = _notes(summary)
    lines += ['## Notes', '', *([f'- {n}' for n in notes] or ['- none']), '']
    lines += ['## Configuration', '', *_config_section(summary), '']
    for method, entry in summary['controllers'].items():
        lines += [f'## `{method}`', '']
        result = by_method.get(method)
        if result is None:
            lines += ['No trials recorded for this method.', '']
            continue
        s = result.search
        if s.passing is None and s.failing is None:
            lines += ['No trial was run.', '']
        else:
            gain, view = plot_path(result, r_p, out / f'{method}_path.png')
            no_load = result.record_at(0.0)
            plot_torque(result, cfg['motor'], no_load, out / f'{method}_torque.png')
            plot_constraints(result, entry, r_p, out / f'{method}_constraints.png')
            at = ' and '.join(f'{kind} ({rec.payload:.4f} kg)' for kind, rec in (
                ('at the DLCC', s.passing), ('at the first failure', s.failing))
                if rec is not None)
            scale = ('true scale' if gain == 1.0 else
                     f'deviation from the desired point drawn ×{_factor_text(gain)}')
            lines += [f'Tip path {at} {view}, {scale} (paper Figs. 4 and 6); beside it the tip '
                      'error and the orientation error (the angle of the tip frame from its '
                      'desired orientation, reported, not a constraint):', '',
                      image(f'{method} tip path', f'{method}_path.png'), '',
                      'Commanded torques against the motor band u⁻…u⁺ (eq. 9) at the recorded '
                      'rotor speeds, at no load, at the DLCC and at the first failure '
                      '(paper Fig. 5):', '',
                      image(f'{method} torques', f'{method}_torque.png'), '',
                      'Worst tip error and utilization of every trial against payload:', '',
                      image(f'{method} constraints vs payload', f'{method}_constraints.png'), '']
        lines += ['Trials, in evaluation order:', '', *_trials_table(entry), '']
    path = out / 'report.md'
    files.write_text(path, '\n'.join(lines))
    return path
