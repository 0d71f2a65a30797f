"""A study's fingerprint: everything that decides its trials' results, as a document and a hash.

Both study folders, the in-process study's output folder and the ROS study's `bags/<study>/`,
are claimed by the study that writes them with this document, as `study.yaml`::

    /**:
      ros__parameters: {…}     Config.to_dict(): a parameters file (`--config study.yaml` reruns)
    fjr_study:
      format: 1
      sha256: …                of everything that decides (below, and the parameters)
      fjr_version: 0.2.0       fjr_sim.__version__
      kind: ''                 the trade-off study the folder holds ('pole sweep -5,-10')
      files:                   robot.urdf and every file it names: {path, sha256 or 'missing'}
      functions:               fjr_sim.compiled.cache_key of each Function that computes trials

A rerun resumes only into a folder of the same fingerprint; `mismatch` names what differs.

Decisions:
- robot.urdf's path does not decide, its content does (the text fjr models the arm from,
  fjr_sim.robot.robot_chain): a copied or moved project still resumes. The path is kept for
  the messages.
- The files a URDF names (`filename` attributes: meshes, textures) are hashed where they
  resolve: relative to the URDF, `file://`, `package://` through the ament index. One that
  does not resolve is recorded as missing, not refused: fjr uses no visual or collision, so it
  cannot change a result, and a URDF whose meshes are in a package not installed here runs.
- functions: per method the engine's chunk (the in-process trials), the law (the ROS
  controller) and the design initial state (both), and the plant step (the ROS plant). One
  fingerprint serves both paths, since their trials agree bit for bit (test_ros_study): a folder
  written over ROS and one written in process stay interchangeable. Each key is computed once
  per process (building the chunk definitions is what costs: README, Faults and guarantees).
Pure: no rclpy.
"""

import functools
import hashlib
import json
from pathlib import Path
import xml.etree.ElementTree as ET

import yaml

from fjr_controller import engine
from fjr_sim import __version__
from fjr_sim import robot as robots
from fjr_sim.compiled import cache_key
from fjr_sim.params import ConfigError
from fjr_sim.params_yaml import dump_yaml, load_yaml
from fjr_sim.plant_step import plant_step_definition

FILE = 'study.yaml'
SECTION = 'fjr_study'
FORMAT = 1
MISSING = 'missing'
SHOWN = 5  # differences named in a refusal
HEADER = ('# fjr study folder: what decides its trials (fjr_dlcc.fingerprint); a rerun resumes '
          'here\n# only with the same fingerprint. Also a parameters file: --config study.yaml\n')


def sha256(data):
    """Hex sha256 of bytes or text (UTF-8)."""
    return hashlib.sha256(data.encode() if isinstance(data, str) else data).hexdigest()


def _named_file(reference, urdf_folder):
    """Where a URDF's `filename` reference resolves, or None if it names no local file."""
    if reference.startswith('package://'):
        package, _, rest = reference[len('package://'):].partition('/')
        try:
            from ament_index_python.packages import get_package_share_directory

            return Path(get_package_share_directory(package)) / rest
        except (ImportError, LookupError, ValueError, OSError):  # OSError: no ament index
            return None
    if reference.startswith('file://'):
        return Path(reference[len('file://'):])
    if '://' in reference:
        return None
    return urdf_folder / reference


def urdf_text(robot):
    """The URDF text fjr models `robot` from: robot_chain's, read again if the file changed.

    robot_chain keeps the chain of a path for the process's life; a long-lived process (a
    notebook, a Dask worker) would otherwise model an edited URDF's old arm.
    """
    text = robots.robot_chain(robot).text
    try:
        current = Path(robot.urdf).read_text(encoding='utf-8')
    except OSError as error:
        raise ConfigError(f'robot.urdf {robot.urdf}: cannot be read ({error.strerror})') from None
    if current != text:
        robots.robot_chain.cache_clear()
        text = robots.robot_chain(robot).text
    return text


def robot_files(robot):
    """{name: {'path', 'sha256'}} of robot.urdf (the text modelled) and each file it names."""
    if robot.planar:
        return {}
    text = urdf_text(robot)
    urdf = Path(robot.urdf).resolve()
    found = {'robot.urdf': {'path': str(urdf), 'sha256': sha256(text)}}
    references = sorted({e.get('filename') for e in ET.fromstring(text).iter()
                         if e.get('filename')})
    for reference in references:
        path = _named_file(reference, urdf.parent)
        try:
            digest = sha256(path.read_bytes()) if path is not None else MISSING
        except OSError:
            digest = MISSING
        found[f'robot.urdf names {reference}'] = {
            'path': str(path) if path is not None else reference, 'sha256': digest}
    return found


@functools.lru_cache(maxsize=64)
def _method_keys(chain, gravity, method, substeps, delay, noisy, quantize, predict):
    return {
        f'engine {method}': cache_key(engine.chunk_definition(
            chain, gravity, method, substeps, delay, noisy, quantize, predict)),
        f'law {method}': cache_key(engine.law_definition(chain, gravity, method)),
        f'design {method}': cache_key(engine.design_state_function(chain, gravity, method)),
    }


@functools.lru_cache(maxsize=16)
def _step_key(chain, gravity, substeps):
    return cache_key(plant_step_definition(chain, gravity, substeps))


def function_keys(config):
    """{what: cache key} of every Function that computes a trial of `config`'s study."""
    chain, gravity = robots.robot_chain(config.robot), config.robot.gravity
    substeps = config.plant.substeps
    structure = engine.sensing_structure(config.sensing)  # robust draws keep it
    keys = {}
    for method in config.study.methods:
        keys.update(_method_keys(chain, gravity, method, substeps, *structure,
                                 config.controller.predict_steps))
    keys['plant step'] = _step_key(chain, gravity, substeps)
    return keys


def _plain(value):
    """`value` as JSON gives it back (tuples as lists), to compare with a loaded document."""
    return json.loads(json.dumps(value))


def decisive(document):
    """What decides in a study.yaml document: all but the paths (and the stored hash)."""
    section = document[SECTION]
    params = _plain(document['/**']['ros__parameters'])
    params.get('robot', {}).pop('urdf', None)  # its content is under files
    return {'format': section['format'], 'fjr_version': section['fjr_version'],
            'kind': section['kind'], 'config': params,
            'files': {name: entry['sha256'] for name, entry in section['files'].items()},
            'functions': dict(section['functions'])}


def digest(document):
    """The sha256 of what decides in `document`."""
    return sha256(json.dumps(decisive(document), sort_keys=True, separators=(',', ':')))


def fingerprint(config, kind=''):
    """The study.yaml document of `config`'s study (of trade-off study `kind`)."""
    document = {'/**': {'ros__parameters': config.to_dict()}, SECTION: {
        'format': FORMAT, 'sha256': '', 'fjr_version': __version__, 'kind': kind,
        'files': robot_files(config.robot), 'functions': function_keys(config)}}
    document[SECTION]['sha256'] = digest(document)
    return document


def document_text(document):
    """study.yaml's text of `document` (floats exact)."""
    return HEADER + dump_yaml(document, sort_keys=False, allow_unicode=True)


def read(path):
    """The document in study.yaml `path`, or None if there is none.

    Raises ConfigError if it cannot be read, or holds no fingerprint of this format (written
    by an older fjr), naming the file.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        document = load_yaml(path.read_text(encoding='utf-8'))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as error:
        raise ConfigError(f'{path} cannot be read ({error})') from None
    section = document.get(SECTION) if isinstance(document, dict) else None
    if not isinstance(section, dict) or section.get('format') != FORMAT:
        raise ConfigError(f'{path} holds no fingerprint of this fjr (written by an older fjr?)')
    try:
        decisive(document)
    except (KeyError, TypeError, AttributeError) as error:
        raise ConfigError(f'{path} holds an incomplete fingerprint (no {error})') from None
    return document


def _flat(mapping, prefix=''):
    out = {}
    for key, value in mapping.items():
        if isinstance(value, dict) and value:
            out.update(_flat(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def _short(value):
    return value[:12] + '…' if value not in (None, MISSING) and len(value) > 12 else (
        value or '(absent)')


def differences(old, new):
    """What differs between two study.yaml documents, as 'what: old → new' (causes first)."""
    a, b = decisive(old), decisive(new)
    out = [f'{key}: {a[key] or "(none)"} → {b[key] or "(none)"}'
           for key in ('fjr_version', 'kind') if a[key] != b[key]]
    flat_a, flat_b = _flat(a['config']), _flat(b['config'])
    out += [f'config.{k}: {flat_a.get(k, "(absent)")!r} → {flat_b.get(k, "(absent)")!r}'
            for k in sorted(flat_a.keys() | flat_b.keys()) if flat_a.get(k) != flat_b.get(k)]
    paths = {name: e['path'] for doc in (old, new) for name, e in doc[SECTION]['files'].items()}
    for name in sorted(a['files'].keys() | b['files'].keys()):
        before, after = a['files'].get(name), b['files'].get(name)
        if before != after:
            what = 'robot.urdf content' if name == 'robot.urdf' else name
            out.append(f'{what} ({paths[name]}): sha256 {_short(before)} → {_short(after)}')
    for name in sorted(a['functions'].keys() | b['functions'].keys()):
        before, after = a['functions'].get(name), b['functions'].get(name)
        if before != after:
            out.append(f'{name}: key {_key_text(before, after)} → {_key_text(after, before)}')
    return out


def _key_text(key, other):
    """A cache key as shown beside `other`: its hash shortened when their names agree."""
    if not key:
        return '(absent)'
    name, _, digits = key.rpartition('_')
    return _short(digits) if other and other.rpartition('_')[0] == name else key


def mismatch(path, new):
    """Why the folder of study.yaml `path` cannot take the study of document `new`; '' if it can.

    It can if it has no study.yaml or one of the same fingerprint. Otherwise the reason reads
    after the folder's name: 'holds another study (fjr_version: 0.2.0 → 0.3.0; …)'.
    """
    try:
        old = read(path)
    except ConfigError as error:
        return f'cannot be resumed: {error}'
    if old is None or decisive(old) == decisive(new):
        return ''
    changed = differences(old, new) or [f'fingerprint sha256 {old[SECTION].get("sha256")} → '
                                        f'{new[SECTION]["sha256"]}']
    more = len(changed) - SHOWN
    return (f'holds another study ({"; ".join(changed[:SHOWN])}'
            f'{f"; {more} more" if more > 0 else ""})')


def check_robot(robot, expected):
    """Raise ConfigError unless this process models `robot` from URDF text of sha256 `expected`.

    A long-lived worker may have read robot.urdf for an earlier study: it reads it again; if
    the file differs from the study's, it changed during the study.
    """
    if robot.planar or robot_sha256(robot) == expected:
        return
    found = sha256(urdf_text(robot))
    if found != expected:
        raise ConfigError(
            f'robot.urdf {robot.urdf} changed during the study (sha256 {_short(expected)} when '
            f'it started, {_short(found)} now): its trials would mix two arms; restore it, or '
            'rerun with --fresh')


def robot_sha256(robot):
    """sha256 of the URDF text this process models `robot` from; '' for the planar arm."""
    return '' if robot.planar else sha256(robots.robot_chain(robot).text)
