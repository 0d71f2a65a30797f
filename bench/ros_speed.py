"""Speed of fjr over ROS 2: lockstep steps per second between processes, trials, the study.

    python bench/ros_speed.py            # lockstep, one trial per method, a 3-trial study
    python bench/ros_speed.py --full     # also the default study over ROS against in-process

Builds the package with colcon into a temporary workspace (as run.sh does), picks a
ROS_DOMAIN_ID from this process id (--domain to choose), keeps DDS on this host
(ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST in this process and every child) and stops every
process it starts. Measured in one run, side by side (the machine may be shared):

1. lockstep: the plant and controller executables as two processes, this process as the DLCC
   supervisor (fjr_dlcc.node.SupervisorNode, the class `ros2 run fjr dlcc` runs). Per method,
   --repeat trials at --payload: steps per second from the first to the last /joint_states
   message of a trial, the wall time of the supervisor's whole trial (parameters, resets,
   5000 lockstep steps, decoding, evaluation) and of writing its rosbag2 recording, beside the
   same trial in one process (fjr_controller.trial.run_trial); and, interleaved with those, the
   first method with the plant's clock_steps at 1 (a /clock every step) against the default;
2. a small study through `python -m fjr_dlcc.launch_study` (three processes, as
   `bash run.sh study` starts them): one method, search of 3 trials (payload_step 2, max_payload
   2, tolerance 1, probe_steps 0), each trial timed from the plant's log lines
   ('run N: trial finished after 5000 steps', ROS timestamps); process start-up until the
   study starts; the whole run against the same study in one process (run_and_report);
3. with --full, the default study (config/paper.yaml) over ROS against in-process, and whether
   both give the same DLCC figures.
"""

import argparse
import itertools
import json
import os
from pathlib import Path
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # before rclpy can load
os.environ.setdefault('MPLBACKEND', 'Agg')
REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))



from fjr_controller.trial import run_trial, setup_trial  # noqa: E402
from fjr_controller.verdict import evaluate  # noqa: E402
from fjr_dlcc.launch_study import start, stop  # noqa: E402  (no rclpy at import)
from fjr_dlcc.study import TrialRecord, method_config, run_and_report  # noqa: E402
from fjr_sim.params import load_config  # noqa: E402
from fjr_sim.params_yaml import dump_yaml, load_yaml  # noqa: E402

LOG_LINE = re.compile(r'\[(\w+)\] \[(\d+\.\d+)\] \[([\w.]+)\]: (.*)')
FINISHED = re.compile(r'run (\d+): trial finished after (\d+) steps')
LOG_FORMAT = '[{severity}] [{time}] [{name}]: {message}'
SMALL_STUDY = {'name': 'bench', 'payload_step': 2.0, 'max_payload': 2.0, 'tolerance': 1.0,
               'probe_steps': 0}


def build_workspace(top):
    """Colcon-build the package into `top` as run.sh does; returns the build's wall time [s]."""
    colcon = shutil.which('colcon', path=os.pathsep.join(
        [str(Path(sys.executable).parent), os.environ.get('PATH', '')]))
    if colcon is None:
        raise FileNotFoundError('colcon not found beside this python or on PATH')
    start = time.perf_counter()
    subprocess.run(
        [colcon, '--log-base', str(top / 'log'), 'build', '--base-paths', str(REPO),
         '--build-base', str(top / 'build'), '--install-base', str(top / 'install'),
         '--symlink-install', '--event-handlers', 'console_direct-'],
        cwd=top, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def workspace_environment(top, domain):
    """os.environ for processes that run the built package (what install/setup.bash gives)."""
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = os.pathsep.join(
        [str(top / 'install' / 'fjr'), sys.prefix, *filter(None, [env.get('AMENT_PREFIX_PATH')])])
    env['PYTHONPATH'] = os.pathsep.join(
        [str(top / 'build' / 'fjr'),
         str(top / 'install' / 'fjr' / 'lib' / f'python{sys.version_info[0]}.{sys.version_info[1]}'
             / 'site-packages'),
         *filter(None, [env.get('PYTHONPATH')])])
    env['ROS_DOMAIN_ID'] = str(domain)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_LOG_DIR'] = str(top / 'ros_log')
    env['RCUTILS_CONSOLE_OUTPUT_FORMAT'] = LOG_FORMAT
    env['MPLBACKEND'] = 'Agg'
    env['PYTHONDONTWRITEBYTECODE'] = '1'
    return env


def cpu_seconds(pid):
    """User + system CPU time [s] a process has used so far (Linux /proc)."""
    fields = Path(f'/proc/{pid}/stat').read_text().rsplit(')', 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def timed_supervisor(node_class):
    """A `node_class` (SupervisorNode) that notes when a trial's first and last state arrive."""
    from rclpy.parameter import Parameter

    class TimedSupervisor(node_class):
        first_state = last_state = 0.0

        def _to_capture(self, method, raw):
            if method == 'on_state' and self._capture is not None:
                now = time.perf_counter()
                if not self._capture.states:
                    self.first_state = now
                self.last_state = now
            super()._to_capture(method, raw)

        def set_plant_clock_steps(self, steps):
            """The plant's clock_steps from the next trial on (the supervisor sets it)."""
            self.set_parameters([Parameter('clock_steps', value=steps)])

    return TimedSupervisor()


def lockstep(top, env, config_path, methods, payload, repeat):
    """Part 1, per method: steps/s, ROS trial, recording, in-process trial [s], steps, CPU [s]."""
    os.environ.update(env)  # this process is the supervisor: same workspace, domain, DDS range
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from fjr_dlcc.node import SupervisorNode
    from fjr_sim.node import CLOCK_STEPS_DEFAULT

    config = load_config(config_path)
    common = ['--params-file', str(config_path), '-p', 'use_sim_time:=true']
    processes = []
    rows = []
    rclpy.init(args=['--ros-args', *common, '-p', f'bags:={top / "bags_lockstep"}'])
    node = executor = spinner = None
    try:
        processes.append(start('plant', [*common, '--log-level', 'warn'], env))
        processes.append(start('controller', [*common, '--log-level', 'warn'], env))
        node = timed_supervisor(SupervisorNode)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, daemon=True)
        spinner.start()
        t0 = time.perf_counter()
        node.wait_for_nodes()
        print(f'  nodes matched after {time.perf_counter() - t0:.2f} s', flush=True)
        recordings = node.recordings(top / 'bags_lockstep')

        def ros_trial_at(cfg, index):
            """Run trial `index` of cfg's method over ROS (the keeper names it first)."""
            recordings.load(setup_trial(cfg, payload), cfg.controller.method, index, payload)
            return node.run_trial(cfg, payload)

        for m in methods:  # warm-up: path cache in every process, first-call costs
            cfg = method_config(config, m)
            ros_trial_at(cfg, 1000)
            run_trial(cfg, payload)
        every_step = f'{methods[0]}, clock_steps 1'  # beside the default /clock rate
        runs = {m: [] for m in [*methods, every_step]}
        for i in range(repeat):
            for m in [*methods, every_step]:
                cfg = method_config(config, methods[0] if m == every_step else m)
                node.set_plant_clock_steps(1 if m == every_step else CLOCK_STEPS_DEFAULT)
                pids = [p.pid for p in processes] + [os.getpid()]
                cpu = [cpu_seconds(pid) for pid in pids]
                index = i + (repeat if m == every_step else 0)  # distinct recording names
                start_time = time.perf_counter()
                trial = ros_trial_at(cfg, index)
                ros_trial = time.perf_counter() - start_time
                cpu = [cpu_seconds(pid) - c for pid, c in zip(pids, cpu)]
                steps = len(trial.t) - 1
                rate = steps / (node.last_state - node.first_state)
                verdict = evaluate(trial, config.study.r_p)
                record = TrialRecord(index, payload, 'search', trial, verdict)
                start_time = time.perf_counter()
                recordings.save(record)
                recording = time.perf_counter() - start_time
                start_time = time.perf_counter()
                run_trial(cfg, payload)
                local = time.perf_counter() - start_time
                runs[m].append((rate, ros_trial, recording, local, steps, cpu))
                print(f'  {m:<12} {rate:>8,.0f} steps/s  trial {ros_trial:.3f} s  '
                      f'recording {recording:.3f} s  in-process {local:.3f} s  CPU during the '
                      f'trial: plant {cpu[0]:.2f} s, controller {cpu[1]:.2f} s, supervisor '
                      f'{cpu[2]:.2f} s', flush=True)
        for m in runs:
            r = runs[m]
            fastest = min(r, key=lambda x: x[1])
            rows.append((m, max(x[0] for x in r), fastest[1], min(x[2] for x in r),
                         min(x[3] for x in r), r[0][4], fastest[5]))
    finally:
        if executor is not None:
            executor.shutdown()
        if spinner is not None:
            spinner.join(5.0)
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for process in reversed(processes):
            stop(process)
    return rows


def write_config(source, target, study_changes):
    """Copy the parameters file `source` to `target` with `study.*` changed."""
    data = load_yaml(Path(source).read_text())
    data['/**']['ros__parameters']['study'].update(study_changes)
    Path(target).write_text(dump_yaml(data, sort_keys=False))
    return target


def launch_study(top, env, config_path, name, timeout):
    """Run `python -m fjr_dlcc.launch_study`; returns (wall [s], log lines, out folder)."""
    out = top / f'results_{name}'
    log = top / f'{name}.log'
    start_time = time.perf_counter()
    wall_start = time.time()
    with open(log, 'w') as stream:
        process = subprocess.Popen(
            [sys.executable, '-m', 'fjr_dlcc.launch_study', '--config', str(config_path),
             '--out', str(out), '--bags', str(top / f'bags_{name}'), '--no-progress'],
            cwd=top, env=env, stdout=stream, stderr=subprocess.STDOUT)
        try:
            code = process.wait(timeout)
        except subprocess.TimeoutExpired:
            code = None
        finally:
            stop(process)  # its nodes die with it (PR_SET_PDEATHSIG)
    wall = time.perf_counter() - start_time
    text = log.read_text()
    if code != 0:
        raise RuntimeError(f'launch_study exited with {code}; log {log}:\n{text[-3000:]}')
    return wall, wall_start, text, out


def trial_times_from_log(text, wall_start):
    """(start-up [s], [trial cycle times [s]]) from the dlcc's and plant's log lines."""
    study_start = None
    finished = []
    for line in text.splitlines():
        match = LOG_LINE.search(line)
        if not match:
            continue
        stamp, name, message = float(match[2]), match[3], match[4]
        if name == 'dlcc' and message.startswith('study ') and study_start is None:
            study_start = stamp
        if name == 'plant' and FINISHED.search(message):
            finished.append(stamp)
    marks = [study_start, *finished]
    return study_start - wall_start, [b - a for a, b in itertools.pairwise(marks)]


def in_process(config_path, out):
    """Wall time [s] and summary of run_and_report on a config, in this process."""
    start_time = time.perf_counter()
    summary = run_and_report(load_config(config_path), out, show_progress=False)
    return time.perf_counter() - start_time, summary


def dlcc_figures(summary):
    """{method: (search DLCC, coefficient DLCC)} of a summary."""
    return {m: (c['search']['dlcc_kg'], c['coefficient']['dlcc_kg'])
            for m, c in summary['controllers'].items()}


def trial_count(summary):
    """Number of trials in a summary."""
    return sum(len(c['search']['trials']) for c in summary['controllers'].values())


def main(argv=None):
    """Build, measure, print the table; always stop what was started."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    parser.add_argument('--payload', type=float, default=1.0, help='lockstep trial payload [kg]')
    parser.add_argument('--repeat', type=int, default=3, help='timed lockstep trials per method')
    parser.add_argument('--domain', type=int, default=10 + os.getpid() % 90,
                        help='ROS_DOMAIN_ID (default from the process id)')
    parser.add_argument('--full', action='store_true',
                        help='also the default study over ROS against in-process')
    parser.add_argument('--keep', action='store_true', help='keep the temporary workspace')
    args = parser.parse_args(argv)
    config = load_config(args.config)
    methods = list(config.study.methods)
    top = Path(tempfile.mkdtemp(prefix='fjr_ros_bench_'))
    print(f'workspace {top}, ROS_DOMAIN_ID={args.domain}, ROS_AUTOMATIC_DISCOVERY_RANGE='
          f'LOCALHOST, {os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f}', flush=True)
    table = [f'{"what":<40} {"figure":>12}  note', '-' * 86]
    try:
        build = build_workspace(top)
        table.append(f'{"colcon build (symlink install)":<40} {build:>10.2f} s')
        env = workspace_environment(top, args.domain)

        print('1. lockstep, plant + controller processes, this process supervising:', flush=True)
        for m, rate, ros, rec, local, steps, cpu in lockstep(top, env, args.config, methods,
                                                             args.payload, args.repeat):
            table.append(f'{"lockstep steps/s, " + m:<40} {rate:>12,.0f}  '
                         f'best of {args.repeat}, {steps} steps')
            table.append(f'{"  trial over ROS, " + m:<40} {ros:>10.3f} s  '
                         f'in-process {local:.3f} s (x{ros / local:.1f}); '
                         f'recording +{rec:.3f} s')
            per_step = [c / steps * 1e6 for c in cpu]
            table.append(f'{"  CPU per step, " + m:<40} {"":>12}  plant {per_step[0]:.0f} '
                         f'us, controller {per_step[1]:.0f} us, supervisor '
                         f'{per_step[2]:.0f} us')

        print('2. small study through fjr_dlcc.launch_study:', flush=True)
        small = write_config(args.config, top / 'small.yaml',
                             {**SMALL_STUDY, 'methods': [methods[0]]})
        wall, wall_start, text, _ = launch_study(top, env, small, 'small', 600)
        startup, cycles = trial_times_from_log(text, wall_start)
        local, summary = in_process(small, top / 'results_small_in_process')
        n = trial_count(summary)
        table.append(f'{"launch_study start-up to first trial":<40} {startup:>10.2f} s  '
                     'processes, node set-up, DDS discovery')
        for i, cycle in enumerate(cycles):
            table.append(f'{f"  study trial {i} ({methods[0]}), log lines":<40} {cycle:>10.3f} s'
                         '  parameters + 5000 steps + evaluation + recording')
        table.append(f'{f"small study over ROS ({n} trials)":<40} {wall:>10.2f} s  '
                     f'in-process {local:.2f} s (x{wall / local:.1f}), both with report')

        if args.full:
            print('3. default study over ROS and in-process:', flush=True)
            wall, _, _, out = launch_study(top, env, Path(args.config), 'full', 3 * 3600)
            ros_summary = json.loads((out / 'summary.json').read_text())
            local, summary = in_process(args.config, top / 'results_full_in_process')
            same = dlcc_figures(ros_summary) == dlcc_figures(summary)
            table.append(f'{f"default study over ROS ({trial_count(ros_summary)} trials)":<40} '
                         f'{wall:>10.1f} s  in-process {local:.1f} s '
                         f'({trial_count(summary)} trials, x{wall / local:.1f}); '
                         f'same DLCC figures: {"yes" if same else "NO"}')
    finally:
        print('\n' + '\n'.join(table))
        if args.keep:
            print(f'kept {top}')
        else:
            shutil.rmtree(top, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
