"""The optimizer's report: optimal.md with its plots, from optimal.json and the two motions.

    optimal_joints.png         link angles of the optimal path and of the 9th-order polynomial
    optimal_tip.png            the tip's path of both, start and goal marked
    optimal_torque.png         each joint's torque against the band of eq. 9 at its rotor speed
    optimal_rotor_speed.png    rotor speeds against the no-load speed ±ω0
    payload_duration.png       with --sweep-duration: payload against the task's duration

Each motion carries its own payload (the polynomial's is its largest, or none if it cannot
do the task unloaded).
"""

from pathlib import Path

import matplotlib

matplotlib.use('Agg')

import matplotlib.pyplot as plt
import numpy as np

from fjr_dlcc import rest_polynomial
from fjr_dlcc.report_format import DASH, METHOD_COLORS, image, kg, number, save, table
from fjr_sim import files
from fjr_sim import robot as robots
from fjr_sim.motor_band import band
from fjr_sim.state import link_angles, rotor_speeds

OPTIMUM, POLYNOMIAL = 'tab:blue', 'tab:gray'


def _motions(config, document, outcome, polynomial):
    """{label: (t, states, torques, payload, colour)} of the optimum and the polynomial."""
    task = outcome.task
    full = outcome.problem.full
    x = outcome.solution.x
    torques = full.torques(x)
    optimum = (full.times, full.states(x), np.vstack([torques, torques[-1:]]), x[-1], OPTIMUM)
    payload = polynomial.payload or 0.0
    movement = rest_polynomial.motion(config, task.q_start, task.q_end, task.duration, payload)
    label = (f'9th-order polynomial, {payload:.3f} kg' if polynomial.payload is not None
             else '9th-order polynomial, unloaded (infeasible)')
    return {f'optimum, {x[-1]:.3f} kg': optimum,
            label: (movement.times, movement.states, movement.torques, payload, POLYNOMIAL)}


def plot_joints(motions, n, path):
    """Link angles against time."""
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 2.2 * n + 0.6), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        for label, (t, x, _, _, color) in motions.items():
            ax.plot(t, x[:, i], color=color, label=label)
        ax.set_ylabel(f'q{i + 1} [rad]')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[-1, 0].set_xlabel('t [s]')
    fig.suptitle('Link angles')
    return save(fig, path)


def plot_tip(config, motions, path):
    """The tip's path (x–y plane of the base) of each motion."""
    numeric = robots.numeric(config.robot)
    fig, ax = plt.subplots(figsize=(6.0, 5.0))
    for label, (_, x, _, _, color) in motions.items():
        tip = numeric.tips(link_angles(x))
        ax.plot(tip[:, 0], tip[:, 1], color=color, label=label)
    ax.plot(*tip[0, :2], 'o', color='black', label='start')
    ax.plot(*tip[-1, :2], 's', color='black', label='goal')
    ax.set_xlabel('x [m]')
    ax.set_ylabel('y [m]')
    ax.set_aspect('equal', adjustable='datalim')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title('Tip path')
    return save(fig, path)


def plot_torques(config, motions, n, path):
    """Each joint's torque against the band [u⁻, u⁺] at its own rotor speed (eq. 9)."""
    motor = robots.motor_vector(config.motor, n)
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 2.4 * n + 0.6), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        for label, (t, x, tau, _, color) in motions.items():
            lo, hi = band(motor, rotor_speeds(x))
            ax.plot(t, tau[:, i], color=color, label=f'τ, {label}')
            ax.plot(t, hi[:, i], color=color, ls=':', lw=1.0)
            ax.plot(t, lo[:, i], color=color, ls=':', lw=1.0)
        ax.set_ylabel(f'τ{i + 1} [N·m]')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, title='dotted: the band u⁺, u⁻ at the rotor speed',
                      title_fontsize=8)
    axes[-1, 0].set_xlabel('t [s]')
    fig.suptitle('Motor torques against the band (eq. 9); the optimum held per period')
    return save(fig, path)


def plot_rotor_speeds(config, motions, n, path):
    """Rotor speeds against the no-load speed ±ω0."""
    no_load = robots.motor_vector(config.motor, n)[n:]
    fig, axes = plt.subplots(n, 1, figsize=(8.0, 2.2 * n + 0.6), sharex=True, squeeze=False)
    for i, ax in enumerate(axes[:, 0]):
        for label, (t, x, _, _, color) in motions.items():
            ax.plot(t, rotor_speeds(x)[:, i], color=color, label=label)
        for sign in (1.0, -1.0):
            ax.axhline(sign * no_load[i], color='black', ls='--', lw=1.0)
        ax.set_ylabel(f'θ̇{i + 1} [rad/s]')
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8, title='dashed: ±ω0', title_fontsize=8)
    axes[-1, 0].set_xlabel('t [s]')
    fig.suptitle('Rotor speeds against the no-load speed')
    return save(fig, path)


def plot_sweep(sweep, path):
    """Payload against the task's duration: optimum, polynomial, the configured path's DLCC."""
    rows = sweep['rows']
    t = [r['duration_s'] for r in rows]
    fig, ax = plt.subplots(figsize=(7.0, 4.5))

    def line(values, **style):
        ax.plot(t, [np.nan if v is None else v for v in values], marker='o', **style)

    line([r['optimum_kg'] for r in rows], color=OPTIMUM, label='optimum (rest to rest)')
    line([r['polynomial_kg'] for r in rows], color=POLYNOMIAL,
         label='9th-order polynomial (rest to rest)')
    for method in rows[0]['path_dlcc_kg']:
        line([r['path_dlcc_kg'][method] for r in rows], color=METHOD_COLORS.get(method),
             ls='--', label=f'configured path, {method} DLCC')
    ax.set_xlabel('duration T [s]')
    ax.set_ylabel('payload [kg]')
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title('Payload against duration')
    return save(fig, path)


def _sweep_lines(sweep):
    methods = list(sweep['rows'][0]['path_dlcc_kg'])
    rows = []
    for r in sweep['rows']:
        optimum = (kg(r['optimum_kg']) if r['optimum_kg'] is not None else
                   f"infeasible (≥ {number(r.get('smallest_feasible_duration_s'), '.3f')} s)")
        rows.append([f"{r['duration_s']:g}", optimum, kg(r['polynomial_kg']),
                     *(kg(r['path_dlcc_kg'][m]) for m in methods), f"{r['wall_s']:.1f}"])
    return ['## Payload against duration', '',
            'Optimum and polynomial: rest to rest from q_start to q_end in T. The configured '
            f"path (T = {sweep['path_duration_s']:g} s) run in T, same geometry: its DLCC per "
            'method (not rest to rest: it starts and ends moving).', '',
            *table(['T [s]', 'optimum [kg]', 'polynomial [kg]',
                    *(f'path {m} [kg]' for m in methods), 'solve [s]'], rows,
                   'r' * (4 + len(methods))), '',
            image('Payload against duration', 'payload_duration.png'), '']


def _closed_loop_lines(closed):
    rows = [[m, kg(e['dlcc_kg']), e['binding'] or DASH, kg(e['coefficient_dlcc_kg']),
             kg(e['robust_dlcc_kg'])] for m, e in closed['methods'].items()]
    return ['## Closed loop along the optimal path', '',
            'What each controller carries along the optimal path with the configured model '
            'error and sensing (`fjr_dlcc.study` on the overlay; its report is in '
            f"`{closed['folder']}/report.md`).", '',
            *table(['method', 'DLCC [kg]', 'binding', 'coefficient [kg]', 'robust [kg]'], rows,
                   'lrlrr'), '']


def write_report(config, document, outcome, polynomial, out):
    """Write out/optimal.md and its plots; returns the path of the markdown."""
    out = Path(out)
    task = document['task']
    lines = ['# The best path: largest payload of a rest-to-rest task', '',
             f"From rest at q = {np.round(task['q_start_rad'], 6).tolist()} rad to rest at "
             f"q = {np.round(task['q_end_rad'], 6).tolist()} rad in {task['duration_s']:g} s "
             f"(tip {np.round(task['start_tip_m'], 4).tolist()} → "
             f"{np.round(task['goal_tip_m'], 4).tolist()} m).", '']
    if not document['feasible']:
        smallest = document['smallest_feasible_duration_s']
        lines += ['**Infeasible**: ' + document['reason'] + '.', '',
                  f'Smallest feasible duration found: {number(smallest, ".3f")} s (payload '
                  f"there {kg(document['payload_at_smallest_duration_kg'], 4)} kg).", '']
        steps = [[f"{s['duration_s']:.3f}", f"{s['least_band_use']:.4f}"]
                 for s in document['duration_search']]
        if steps:
            lines += ['Duration search (least band use any path needs unloaded; ≤ 1 fits):',
                      '', *table(['T [s]', 'least band use'], steps, 'rr'), '']
    else:
        n = len(task['q_start_rad'])
        motions = _motions(config, document, outcome, polynomial)
        plot_joints(motions, n, out / 'optimal_joints.png')
        plot_tip(config, motions, out / 'optimal_tip.png')
        plot_torques(config, motions, n, out / 'optimal_torque.png')
        plot_rotor_speeds(config, motions, n, out / 'optimal_rotor_speed.png')
        solver, loop = document['solver'], document['open_loop']
        poly = document['polynomial']
        tr = document['transcription']
        lines += [
            *table(['path', 'payload [kg]'], [
                ['optimum (this solve)', kg(document['payload_kg'], 4)],
                ['9th-order polynomial', kg(poly['payload_kg'], 4) if poly['feasible']
                 else f"infeasible (utilization {poly['utilization_unloaded']:.3f} unloaded)"]],
                'lr'), '',
            f"What binds: {document['binding']}. Started from {document['start']}. "
            f"Transcription: {tr['kind']}; degree {tr['degree']}, {tr['segments']} spans, "
            f"{tr['periods']} periods of {tr['control_period_s'] * 1e3:g} ms; band reserve "
            f"{tr['band_reserve']:g} (left to the feedback), margin {tr['band_margin']:g} of "
            'the band that remains.', '',
            f"IPOPT: {solver['status']}, {solver['iterations']} iterations in "
            f"{len(solver['rounds'])} exchange rounds ({solver['rounds'][-1]['rows']} band rows "
            f"at the end), {solver['wall_s']:.2f} s wall, {solver['cpu_s']:.2f} s CPU; KKT "
            f"residuals over every period: stationarity {solver['kkt']['stationarity']:.1e}, "
            f"primal {solver['kkt']['primal']:.1e}, complementarity "
            f"{solver['kkt']['complementarity']:.1e}.", '',
            f"The torque table replayed open loop in the plant from rest: largest utilization "
            f"{loop['max_utilization']:.6f}; at T the tip {loop['end_tip_error_m'] * 1e6:.3f} µm "
            f"from the goal (R_p = {loop['r_p_m'] * 1e3:g} mm), speeds: links "
            f"{loop['end_link_speed_rad_s']:.2e}, rotors {loop['end_rotor_speed_rad_s']:.2e} "
            f"rad/s; largest correction of the period commands "
            f"{loop['max_correction_nm']:.2e} N·m. " + ('Passed.' if loop['passed'] else
                                                        'FAILED.'), '',
            image('Link angles', 'optimal_joints.png'), '',
            image('Tip path', 'optimal_tip.png'), '',
            image('Torques against the band', 'optimal_torque.png'), '',
            image('Rotor speeds', 'optimal_rotor_speed.png'), '']
        if 'closed_loop' in document:
            lines += _closed_loop_lines(document['closed_loop'])
    if 'sweep' in document:
        plot_sweep(document['sweep'], out / 'payload_duration.png')
        lines += _sweep_lines(document['sweep'])
    path = out / 'optimal.md'
    files.write_text(path, '\n'.join(lines))
    return path
