"""Messages published at given monotonic times by a C thread, off the interpreter (pure: no rclpy).

A real arm's driver publishes its state at the tick from a compiled real-time loop. The emulated
arm (fjr_sim.node, mode free) computes each state ahead in Python, and a TimedSender
(fjr_sim/timed_sender.c) sends the CDR bytes at their due time from a thread of its own:
SCHED_FIFO where allowed, never waiting for the interpreter's lock, on the node's own rcl
publisher (`rclpy Publisher.handle.pointer`), so the node, its name and its QoS stay as they
were. What a state costs Python (its integration, its encoding, the lock) then delays it only
when it takes more than a period. Messages go out in the order offered; each one's send time
is read back with `wait_sent`.

The C is built at first use with the system compiler against the rcl headers and libraries of
the ROS 2 wheels in this interpreter's prefix, and cached as the trial engine's Functions are
(fjr_sim.compiled: hashed, owner-checked). Without a compiler, SenderError says so.
"""

import ctypes
from pathlib import Path
import sysconfig
import threading
from typing import NamedTuple

from fjr_sim.compiled import c_library
from fjr_sim.realtime import PRIORITY
from fjr_sim.schema import ConfigError

SOURCE = Path(__file__).with_name('timed_sender.c')
SLOTS = 64  # messages queued at most (SLOTS in timed_sender.c)
_I64 = ctypes.POINTER(ctypes.c_int64)


class SenderError(ConfigError):
    """No TimedSender can run here (no compiler, no rcl headers); says what to install."""


class Sent(NamedTuple):
    """A message that went out."""

    due_ns: int  # when it was due (monotonic) [ns]
    sent_ns: int  # when rcl_publish_serialized_message returned (monotonic) [ns]
    rc: int  # its return code (0: RCL_RET_OK)


def rcl_flags():
    """The compiler's include folders and libraries: the wheels' under this prefix."""
    prefix = Path(sysconfig.get_path('data'))
    include = prefix / 'include'
    if not (include / 'rcl' / 'rcl' / 'publisher.h').is_file():
        raise SenderError(f'the emulated arm needs the rcl headers of the ROS 2 wheels under '
                          f'{include} (ros-jazzy-rclpy installs them); none found')
    folders = sorted(p for p in include.iterdir() if p.is_dir())
    lib = prefix / 'lib'
    return (*(f'-I{p}' for p in folders), f'-L{lib}', f'-Wl,-rpath,{lib}', '-lrcl',
            '-lrcutils', '-lpthread')


def _library():
    """The loaded C library, its functions typed."""
    lib = c_library('fjr_timed_sender', SOURCE.read_text(), rcl_flags())
    if lib is None:
        raise SenderError('the emulated arm sends its states from compiled C and needs a C '
                          'compiler: on Debian, apt-get install gcc')
    lib.fjr_sender_new.restype = ctypes.c_void_p
    lib.fjr_sender_new.argtypes = [ctypes.c_void_p, ctypes.c_int]
    lib.fjr_sender_realtime.argtypes = [ctypes.c_void_p]
    lib.fjr_sender_offer.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.c_char_p,
                                     ctypes.c_size_t]
    lib.fjr_sender_wait_sent.argtypes = [ctypes.c_void_p, ctypes.c_int64, _I64, _I64,
                                         ctypes.POINTER(ctypes.c_int)]
    lib.fjr_sender_stop.argtypes = [ctypes.c_void_p]
    lib.fjr_sender_free.argtypes = [ctypes.c_void_p]
    return lib


class TimedSender:
    """Publishes on the rcl publisher at address `publisher` at the times offered.

    The publisher must outlive it: `close()` first. `priority` > 0: its thread at SCHED_FIFO
    `priority` if allowed (`realtime` says whether).
    """

    _lib = None

    def __init__(self, publisher, priority=PRIORITY + 1):
        if TimedSender._lib is None:
            TimedSender._lib = _library()
        self._handle = self._lib.fjr_sender_new(publisher, priority)
        if not self._handle:
            raise MemoryError('the timed sender could not start its thread')
        self.realtime = bool(self._lib.fjr_sender_realtime(self._handle))
        self._due, self._sent, self._rc = ctypes.c_int64(), ctypes.c_int64(), ctypes.c_int()
        self._closing = threading.Lock()  # stop() from any thread, close() from another

    def offer(self, due_ns, data):
        """Queue the bytes `data` to go out at monotonic `due_ns`; False if SLOTS are queued."""
        rc = self._lib.fjr_sender_offer(self._handle, due_ns, data, len(data))
        if rc == -2:
            raise MemoryError(f'the timed sender could not hold a message of {len(data)} bytes')
        return rc == 0

    def wait_sent(self, timeout_ns):
        """The Sent of the oldest message not read back, once it went out.

        None if it did not within `timeout_ns` [ns], or after `stop()`. The interpreter runs on
        meanwhile.
        """
        got = self._lib.fjr_sender_wait_sent(self._handle, timeout_ns, ctypes.byref(self._due),
                                             ctypes.byref(self._sent), ctypes.byref(self._rc))
        return Sent(self._due.value, self._sent.value, self._rc.value) if got else None

    def stop(self):
        """Nothing more goes out from now on (queued messages are dropped); does not block.

        Any thread may call it, also while another closes the sender.
        """
        with self._closing:
            if self._handle:
                self._lib.fjr_sender_stop(self._handle)

    def close(self):
        """Stop, end the thread and free it (at once).

        Offer and wait from the thread that closes, or before.
        """
        with self._closing:
            handle, self._handle = self._handle, None
            if handle:
                self._lib.fjr_sender_free(handle)
