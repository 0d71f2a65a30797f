"""A launcher's claim on its ROS domain, which fjr's test runs respect (no rclpy).

fjr's tests run their nodes in private ROS domains, each claimed by an exclusive flock on
`/tmp/fjr_ros_domain_<id>.lock` (test/ros_fixtures.py). A study or a hardware run holds a shared
flock on the lock of its own domain while it runs: a test run then picks another domain, and a
run is refused, naming it, in a domain a test run holds — unless that test run started it:
it says so with HELD_ENV = <domain> in its environment.
"""

from contextlib import contextmanager
import errno
import fcntl
import os

LOCK_PATTERN = '/tmp/fjr_ros_domain_{}.lock'
HELD_ENV = 'FJR_DOMAIN_HELD'  # the domain the process that started this one claimed for it


class DomainInUseError(RuntimeError):
    """An fjr test run holds this ROS domain."""


@contextmanager
def domain_claim(domain=None):
    """Hold a shared claim on ROS domain `domain` (default: $ROS_DOMAIN_ID, else 0)."""
    if domain is None:
        domain = int(os.environ.get('ROS_DOMAIN_ID') or 0)
    if os.environ.get(HELD_ENV) == str(domain):
        yield domain
        return
    with open(LOCK_PATTERN.format(domain), 'a') as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                raise DomainInUseError(
                    f'ROS_DOMAIN_ID {domain} is in use by an fjr test run ({lock.name}); '
                    'choose another domain (export ROS_DOMAIN_ID=...)') from None
            raise
        yield domain
