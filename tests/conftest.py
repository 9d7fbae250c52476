"""Test-session set-up shared by every test.

DDS isolation: every pytest session takes a ROS domain id of its own (an exclusive lock file
per id, so two runs on this machine never share one) and restricts discovery to localhost.
Both are exported in os.environ before anything imports rclpy, so child processes inherit them.

Shared memory: the fault tests SIGKILL DDS processes by design, and Fast DDS leaves the
segments of a killed process in /dev/shm (1,063 files, 179 MB after a day of runs). The session
ends with Fast DDS's own cleaner, ``fastdds shm clean``, which removes only segments whose lock
no live process holds.
"""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path

import pytest
from dds_shm import clean_dead_shm

_LOCK_DIR = Path(tempfile.gettempdir())
# Fast DDS maps domain ids to UDP ports 7400 + 250*id (+offsets); stay well inside 0..101.
_DOMAIN_IDS = list(range(20, 100))
_held_lock = None


def _claim_domain_id() -> int:
    """Lock and return a domain id no other live test session on this machine holds."""
    global _held_lock
    ids = _DOMAIN_IDS[:]
    random.Random(os.getpid()).shuffle(ids)
    for domain_id in ids:
        fh = open(_LOCK_DIR / f"hunting-dds-domain-{domain_id}.lock", "w")
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            continue
        _held_lock = fh  # held for the life of the session
        return domain_id
    raise RuntimeError("no free ROS_DOMAIN_ID in 20..99 for this test session")


if "HUNTING_TEST_DOMAIN_ID" not in os.environ:
    os.environ["HUNTING_TEST_DOMAIN_ID"] = str(_claim_domain_id())
os.environ["ROS_DOMAIN_ID"] = os.environ["HUNTING_TEST_DOMAIN_ID"]
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_report_header(config):
    return f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} (exclusive), discovery LOCALHOST"


@pytest.fixture
def ros_env() -> dict[str, str]:
    """Environment for child processes that join this session's isolated DDS domain."""
    return dict(os.environ)


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    terminalreporter.write_line(clean_dead_shm())
