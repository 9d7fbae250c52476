"""Real middleware: two processes exchange hunting_msgs over Fast DDS at 1 kHz.

The source publishes 3000 VehicleState messages at 1 kHz; the echo answers each with an
ActuatorCommand. Checked: every message arrived, once, in order, with the content that is a
known function of its seq; both ways. The negative control runs the echo on another DDS
domain and shows that the same checks then fail (nothing arrives), which is also the proof
that the session's domain isolation works.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros

PEER = Path(__file__).with_name("dds_peer.py")
COUNT = 3000


def _run_pair(tmp_path: Path, env: dict, echo_env: dict, timeout: float = 20.0):
    e_out, s_out = tmp_path / "echo.json", tmp_path / "source.json"
    echo = subprocess.Popen([sys.executable, str(PEER), "echo", "--count", str(COUNT),
                             "--timeout", str(timeout), "--out", str(e_out)], env=echo_env)
    try:
        subprocess.run([sys.executable, str(PEER), "source", "--count", str(COUNT),
                        "--timeout", str(timeout), "--out", str(s_out)],
                       env=env, check=True, timeout=timeout + 30)
        echo.wait(timeout=timeout + 30)
    finally:
        if echo.poll() is None:
            echo.kill()
    return json.loads(s_out.read_text()), json.loads(e_out.read_text())


def exchange_problems(source: dict, echo: dict, count: int) -> list[str]:
    """Everything wrong with one exchange; empty when all arrived complete and in order."""
    problems = []
    expected = list(range(count))
    if source.get("error"):
        problems.append(source["error"])
    if echo["received"] != expected:
        problems.append(f"echo received {len(echo['received'])}/{count} states "
                        f"(in order: {echo['received'] == sorted(echo['received'])})")
    if source["answers"] != expected:
        problems.append(f"source received {len(source['answers'])}/{count} commands")
    if echo["bad_content"] or source["bad_content"]:
        problems.append(f"content mismatch: {echo['bad_content'][:5]} {source['bad_content'][:5]}")
    return problems


@pytest.mark.parametrize("attempt", [1, 2, 3])
def test_two_processes_exchange_at_1khz(tmp_path, ros_env, attempt):
    source, echo = _run_pair(tmp_path, ros_env, ros_env)
    problems = exchange_problems(source, echo, COUNT)
    rtt_ms = np.asarray(source["rtt_s"]) * 1e3
    if rtt_ms.size:
        print(f"\nattempt {attempt}: {len(source['answers'])}/{COUNT} round trips in "
              f"{source['elapsed_s']:.3f} s; RTT p50 {np.percentile(rtt_ms, 50):.3f} ms "
              f"p99 {np.percentile(rtt_ms, 99):.3f} ms max {rtt_ms.max():.3f} ms")
    assert not problems, problems
    # Publishing really ran at 1 kHz (loose: the machine is shared), not in a burst.
    assert 0.9 * COUNT / 1000.0 < source["elapsed_s"] < 2.0 * COUNT / 1000.0


def test_negative_control_other_domain_hears_nothing(tmp_path, ros_env):
    other = dict(ros_env)
    other["ROS_DOMAIN_ID"] = str((int(ros_env["ROS_DOMAIN_ID"]) + 1) % 100 + 100)
    source, echo = _run_pair(tmp_path, ros_env, other, timeout=3.0)
    problems = exchange_problems(source, echo, COUNT)
    assert source.get("error") == "peer never discovered"
    assert echo["received"] == []
    assert problems, "the checks must fail when no message arrives"
