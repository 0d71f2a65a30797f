"""The README's main command, `bash run.sh study`, runs and produces what the README says.

It sets up (the .venv exists already when this suite runs under `bash run.sh test`), builds the
package with colcon, runs the study over ROS in three processes and leaves the report and the
recordings where it prints. A reduced study (one method, coarse search) keeps it to ~30 s; the
paper's four laws over ROS are compared with the in-process study in test_ros_study.
"""

import os
from pathlib import Path
import shutil
import subprocess

from conftest import PAPER_YAML, REPO
import yaml

from fjr_dlcc.domain_lock import HELD_ENV


def reduced_config(path):
    """config/paper.yaml with a short study: feedforward only, 0.5 kg steps, 0.1 kg tolerance."""
    document = yaml.safe_load(PAPER_YAML.read_text())
    study = document['/**']['ros__parameters']['study']
    study.update(name='main_job', methods=['feedforward'], payload_step=0.5, tolerance=0.1,
                 probe_steps=0, max_payload=2.0)
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def test_run_sh_study_writes_report_and_recordings(tmp_path, ros_domain_id):
    """Exit 0; results/<study>/ and bags/<study>/ as the README says; no node left behind.

    Run without --out and --bags, as the README runs it; the study's folders are removed after.
    """
    config = reduced_config(tmp_path / 'study.yaml')
    out, bags = REPO / 'results' / 'main_job', REPO / 'bags'
    try:
        check_main_job(config, out, bags, ros_domain_id)
    finally:
        shutil.rmtree(out, ignore_errors=True)
        shutil.rmtree(bags / 'main_job', ignore_errors=True)


def check_main_job(config, out, bags, ros_domain_id):
    """Run `bash run.sh study --config <config>` and check what it leaves."""
    env = {k: v for k, v in os.environ.items() if k != 'ROS_AUTOMATIC_DISCOVERY_RANGE'}
    env['ROS_DOMAIN_ID'] = str(ros_domain_id)
    env[HELD_ENV] = str(ros_domain_id)  # the session holds it for this run
    result = subprocess.run(
        ['bash', str(REPO / 'run.sh'), 'study', '--config', str(config), '--no-progress'],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert 'ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST' in result.stdout  # run.sh set it
    assert 'recordings: bags/main_job/' in result.stdout
    assert 'report: results/main_job/report.md' in result.stdout
    assert (out / 'summary.json').is_file()
    assert 'feedforward' in (out / 'report.md').read_text()
    assert list(out.glob('*.png'))
    trials = sorted(p for p in (bags / 'main_job').iterdir() if p.is_dir())
    assert trials
    for trial in trials:
        assert (trial / 'metadata.yaml').is_file()
        assert (trial / f'{trial.name}_0.mcap').stat().st_size > 0
    leftovers = subprocess.run(['pgrep', '-f', str(REPO / 'install' / 'fjr' / 'lib' / 'fjr')],
                               capture_output=True, text=True, check=False)
    assert leftovers.stdout.strip() == '', leftovers.stdout
    assert Path(REPO / 'install' / 'fjr' / 'lib' / 'fjr' / 'dlcc').exists()
