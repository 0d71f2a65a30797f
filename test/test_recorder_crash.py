"""BagWriter is crash safe: a recording takes its name only when complete; leftovers are removed.

References: the folder listing at each stage, the independent `rosbags` reader for what is kept,
and a writer process killed with SIGKILL mid-recording (the fault the design is for).
"""

import errno
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest
from rosbags.rosbag2 import Reader

from fjr_dlcc import recorder
from fjr_dlcc.recorder import BagWriter, partial_directory, remove_partial_recordings
from fjr_ros.cdr import encode_clock
from fjr_sim.files import WriteError

REPO = Path(__file__).resolve().parent.parent
PERIOD_NS = 1_000_000
KILLED_WRITER = """
import sys
from fjr_ros.cdr import encode_clock
from fjr_dlcc.recorder import BagWriter
bag = BagWriter(sys.argv[1], {'method': 'link_fl'}, chunk_size=1024)
bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
for k in range(2000):
    bag.write('/clock', encode_clock(k * 1000000), k * 1000000)
print('written', flush=True)
sys.stdin.read()  # until killed
"""


def write_clock(directory, count=5):
    """A finished recording of `count` /clock messages; returns the writer."""
    with BagWriter(directory, {'method': 'link_fl'}) as bag:
        bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        for k in range(count):
            bag.write('/clock', encode_clock(k * PERIOD_NS), k * PERIOD_NS)
    return bag


def message_count(directory):
    """Messages rosbags reads from a recording folder."""
    with Reader(directory) as reader:
        return sum(1 for _ in reader.messages())


def test_the_recording_takes_its_name_only_when_closed(tmp_path):
    directory = tmp_path / 'link_fl_000_0.000000kg'
    partial = partial_directory(directory)
    assert partial.name == f'link_fl_000_0.000000kg.partial-{os.getpid()}'
    with BagWriter(directory, {'method': 'link_fl'}) as bag:
        bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        bag.write('/clock', encode_clock(0), 0)
        assert sorted(p.name for p in tmp_path.iterdir()) == [partial.name]
        assert [p.name for p in partial.iterdir()] == ['link_fl_000_0.000000kg_0.mcap']
    assert sorted(p.name for p in tmp_path.iterdir()) == [directory.name]
    assert sorted(p.name for p in directory.iterdir()) == [
        'link_fl_000_0.000000kg_0.mcap', 'metadata.yaml']
    assert message_count(directory) == 1


def test_a_recording_whose_finish_fails_keeps_its_temporary_name(tmp_path, monkeypatch):
    directory = tmp_path / 'trial'
    bag = BagWriter(directory)
    bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')

    def disk_full():
        raise OSError(28, 'No space left on device')

    monkeypatch.setattr(bag._mcap, 'finish', disk_full)
    with pytest.raises(WriteError, match=f'^cannot write {directory}: No space left on device; '
                                         'free space on its file system'):
        bag.close()
    assert not directory.exists()
    assert partial_directory(directory).is_dir()
    assert remove_partial_recordings(tmp_path) == [partial_directory(directory)]
    assert list(tmp_path.iterdir()) == []


def test_a_writer_killed_mid_recording_leaves_only_a_temporary_folder(tmp_path):
    """SIGKILL of a writing process: no folder of the recording's name; the rerun cleans up."""
    finished = tmp_path / 'link_fl_000_0.000000kg'
    write_clock(finished)
    directory = tmp_path / 'link_fl_001_1.000000kg'
    writer = subprocess.Popen([sys.executable, '-c', KILLED_WRITER, str(directory)],
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              env={**os.environ, 'PYTHONPATH': str(REPO)})
    try:
        assert writer.stdout.readline() == 'written\n'
    finally:
        writer.send_signal(signal.SIGKILL)
        writer.communicate(timeout=30)
    partial = partial_directory(directory, writer.pid)
    assert sorted(p.name for p in tmp_path.iterdir()) == [finished.name, partial.name]
    assert message_count(finished) == 5  # the finished recording is untouched
    assert remove_partial_recordings(tmp_path) == [partial]
    assert [p.name for p in tmp_path.iterdir()] == [finished.name]
    write_clock(directory)  # the rerun writes the trial under its name
    assert message_count(directory) == 5


def test_cleanup_removes_only_fjr_temporary_folders_of_dead_writers(tmp_path):
    alive = subprocess.Popen([sys.executable, '-c', 'import sys; sys.stdin.read()'],
                             stdin=subprocess.PIPE)
    try:
        dead = subprocess.run([sys.executable, '-c', 'import os; print(os.getpid())'],
                              capture_output=True, text=True, check=True)
        dead_pid = int(dead.stdout)
        kept = [tmp_path / f'b.partial-{alive.pid}',  # its writer still runs
                tmp_path / f'c.partial-{dead_pid}',  # holds a file BagWriter does not write
                tmp_path / 'd.partial-x',  # not the pattern
                tmp_path / 'e']  # a recording
        removed = tmp_path / f'a.partial-{dead_pid}'
        for folder in (*kept, removed):
            folder.mkdir()
        (removed / 'a_0.mcap').write_bytes(b'')
        (kept[1] / 'notes.txt').write_text('mine')
        (tmp_path / f'f.partial-{dead_pid}').write_text('a file, not a folder')
        reused = tmp_path / f'g.partial-{alive.pid}'  # an hour old: not the live process's
        reused.mkdir()
        (reused / 'g_0.mcap').write_bytes(b'')
        hour_ago = time.time() - 3600.0
        os.utime(reused, (hour_ago, hour_ago))
        assert remove_partial_recordings(tmp_path) == [removed, reused]
        assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
            [p.name for p in kept] + [f'f.partial-{dead_pid}'])
    finally:
        alive.communicate(timeout=30)
    assert remove_partial_recordings(tmp_path / 'missing') == []


class FullFile:
    """A file on a file system that fills up after `room` bytes: then writes fail (ENOSPC)."""

    def __init__(self, f, room):
        self._f, self._room = f, room

    def write(self, data):
        if len(data) > self._room:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._room -= len(data)
        return self._f.write(data)

    def tell(self):
        return self._f.tell()

    def flush(self):
        self._f.flush()

    def close(self):
        self._f.close()


@pytest.mark.parametrize('room', [0, 4096])
def test_a_full_disk_names_the_recording(tmp_path, monkeypatch, room):
    """ENOSPC as the MCAP header (no room) or a later chunk is written.

    A WriteError naming the recording, and no folder of its name.
    """
    directory = tmp_path / 'link_fl_000_0.000000kg'
    monkeypatch.setattr(recorder, 'open', lambda path, mode: FullFile(open(path, mode), room),
                        raising=False)
    with pytest.raises(WriteError) as caught:
        with BagWriter(directory, {'method': 'link_fl'}, chunk_size=1024) as bag:
            bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
            for k in range(2000):
                bag.write('/clock', encode_clock(k * PERIOD_NS), k * PERIOD_NS)
    assert str(caught.value).startswith(f'cannot write {directory}: No space left on device; '
                                        'free space on its file system')
    assert not directory.exists()
