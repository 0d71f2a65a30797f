"""SIGINT, SIGTERM and SIGHUP as an exception in the main thread, held while a file is written."""

from contextlib import contextmanager
import signal


class Interrupted(BaseException):
    """SIGINT, SIGTERM or SIGHUP ends the study; raised in the main thread."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Interruption:
    """Turns SIGINT, SIGTERM and SIGHUP into Interrupted (the first one's) in the main thread.

    Raised by the handler, again by `check()` (in case a __del__ swallowed it) and by each
    later signal, until `hold()` (the shutdown has begun). Inside `deferred()` (a recording
    being written) it is raised when the block ends.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self):
        self.signum = None
        self._depth = 0
        self._held = False

    def install(self):
        """Handle the signals from now on (call from the main thread)."""
        for signum in self.SIGNALS:
            signal.signal(signum, self._handle)

    def hold(self):
        """From now on only note signals."""
        self._held = True

    def check(self):
        """Raise Interrupted if a signal came (outside `deferred()`, before `hold()`)."""
        if not self._depth:
            self._raise()

    @contextmanager
    def deferred(self):
        """A block that a signal does not interrupt; it is raised as the block ends."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
        self._raise()

    def _handle(self, signum, frame):
        if self.signum is None:
            self.signum = signum
        if not self._depth:
            self._raise()

    def _raise(self):
        if self.signum is not None and not self._held:
            raise Interrupted(self.signum)
