"""The test session's shared-memory cleanup (tests/dds_shm.py, run by tests/conftest.py): Fast DDS
segments of a SIGKILLed process are removed, those of a live process are kept."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from dds_shm import clean_dead_shm

pytestmark = pytest.mark.ros

SHM = Path("/dev/shm")
SEGMENT = re.compile(r"^fastdds_[0-9a-f]{16}(_el)?$")
# a DDS participant with a writer, alive until killed (prints 'up' once it exists)
PEER = """
import sys, time, rclpy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node('shm_peer')
pub = node.create_publisher(String, 'shm_cleanup_probe', 10)
print('up', flush=True)
while True:
    pub.publish(String(data='x'))
    time.sleep(0.05)
"""


def _segments() -> set[str]:
    """A participant's own segments and their lock files (ports, fastdds_port*, can be shared
    by every participant of a domain and are not a process's own)."""
    if not SHM.is_dir():
        return set()
    return {p.name for p in SHM.glob("fastdds_*") if SEGMENT.match(p.name)}


def _start(env) -> subprocess.Popen:
    p = subprocess.Popen([sys.executable, "-c", PEER], env=env, stdout=subprocess.PIPE,
                         text=True)
    assert p.stdout.readline().strip() == "up"
    return p


@pytest.mark.skipif(not SHM.is_dir(), reason="no /dev/shm on this platform")
def test_segments_of_a_killed_process_go_those_of_a_live_one_stay(ros_env):
    before = _segments()
    killed = _start(ros_env)
    time.sleep(0.5)  # its transports are open
    mine_killed = _segments() - before
    live = _start(ros_env)
    try:
        time.sleep(0.5)
        mine_live = _segments() - before - mine_killed
        assert mine_killed and mine_live, "Fast DDS opened no shared-memory segment"
        killed.send_signal(signal.SIGKILL)
        killed.wait(timeout=10)
        assert mine_killed <= _segments(), "a SIGKILLed process leaves its segments"
        summary = clean_dead_shm()
        after = _segments()
        assert "cleaned" in summary, summary
        assert not (mine_killed & after), f"left: {sorted(mine_killed & after)}"
        assert mine_live <= after, f"a live process lost {sorted(mine_live - after)}"
    finally:
        for p in (killed, live):
            if p.poll() is None:
                p.kill()
            p.wait(timeout=10)
            p.stdout.close()
