"""A launcher's claim on its ROS domain against a test run's (fjr_dlcc.domain_lock).

Reference: flock(2) semantics on separate open file descriptions of the same lock file (each
open() is its own, so one process plays both sides).
"""

import fcntl

import pytest

from fjr_dlcc.domain_lock import HELD_ENV, LOCK_PATTERN, DomainInUseError, domain_claim

DOMAIN = 231  # outside the tests' 10…100 and ROS's usual 0…101: no real run is disturbed


def test_a_launcher_is_refused_where_a_test_run_holds_the_domain(monkeypatch):
    monkeypatch.delenv(HELD_ENV, raising=False)
    with open(LOCK_PATTERN.format(DOMAIN), 'a') as test_run:
        fcntl.flock(test_run, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with pytest.raises(DomainInUseError, match=f'ROS_DOMAIN_ID {DOMAIN} is in use'):
            with domain_claim(DOMAIN):
                pass
        monkeypatch.setenv(HELD_ENV, str(DOMAIN))  # the test run started this launcher
        with domain_claim(DOMAIN) as claimed:
            assert claimed == DOMAIN


def test_a_test_run_cannot_take_a_domain_a_launcher_holds(monkeypatch):
    monkeypatch.delenv(HELD_ENV, raising=False)
    monkeypatch.setenv('ROS_DOMAIN_ID', str(DOMAIN))
    with domain_claim() as claimed, open(LOCK_PATTERN.format(DOMAIN), 'a') as test_run:
        assert claimed == DOMAIN
        with pytest.raises(BlockingIOError):
            fcntl.flock(test_run, fcntl.LOCK_EX | fcntl.LOCK_NB)
    with open(LOCK_PATTERN.format(DOMAIN), 'a') as test_run:  # released after the run
        fcntl.flock(test_run, fcntl.LOCK_EX | fcntl.LOCK_NB)
