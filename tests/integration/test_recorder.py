"""The recorder over real DDS: a publisher process at 1 kHz, the ``recorder`` console script in
another process, real files. Checked: what rosbags and the mcap library read back equals what
was published (counts, seq contiguity, content), SIGINT and SIGTERM close the bag cleanly, and
a SIGKILL leaves a file readable up to its last complete chunk, which ``hunting bag repair``
(here: bag.repair) turns back into a complete bag.
"""

from __future__ import annotations

import io
import json
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.exceptions import EndOfFile
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.decoder import DecoderFactory
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from test_nodes_support import executor_with, ros_context, spin_until

from hunting_analysis import bag as bagmod
from hunting_msgs.msg import VehicleState

pytestmark = pytest.mark.ros


class _Published(Node):
    """Every vehicle_state seq heard with its DDS source timestamp (the publisher's write time,
    system clock, ns): which states had been published by a given instant, however late this
    process got to read them (a loaded machine delayed a plain listener by seconds)."""

    def __init__(self, context):
        super().__init__("published_seq", context=context)
        self.source_ns: dict[int, int] = {}
        # reliable, volatile (the peer's writer is), deep enough for the whole test
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=20000,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.create_subscription(VehicleState, "/vehicle_state", self._on, qos)

    def _on(self, m: VehicleState, info) -> None:
        self.source_ns[int(m.seq)] = int(info["source_timestamp"])

    def newest_before(self, t_ns: int) -> int:
        return max((k for k, t in self.source_ns.items() if t <= t_ns), default=-1)


PEER = Path(__file__).resolve().parents[1] / "e2e" / "graph_peers.py"
SEQ_TOPICS = ("/vehicle_state", "/actuator_command")


class Recorder:
    """The recorder process with its stdout collected line by line in a thread."""

    def __init__(self, bag: Path, env: dict, *extra: str):
        exe = shutil.which("recorder", path=str(Path(sys.executable).parent)) or "recorder"
        self.proc = subprocess.Popen([exe, "-o", str(bag), "--expect-seq-from", "0", *extra],
                                     env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     text=True)
        self.lines: list[str] = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.wait_for("recorder: ready")

    def _read(self) -> None:
        for line in self.proc.stdout:
            self.lines.append(line.rstrip("\n"))

    def wait_for(self, prefix: str, timeout: float = 30.0) -> str:
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            for line in list(self.lines):
                if line.startswith(prefix):
                    return line
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.02)
        raise AssertionError(f"no line {prefix!r} from the recorder: {self.lines}")

    def stop(self, sig=signal.SIGINT, timeout: float = 20.0) -> str:
        if sig is not None:
            self.proc.send_signal(sig)
        self.proc.wait(timeout=timeout)
        self._reader.join(timeout=5)
        return "\n".join(self.lines)

    def kill_if_alive(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


def run_publisher(tmp: Path, env: dict, *args: str, wait: bool = True):
    out = tmp / "pub.json"
    cmd = [sys.executable, str(PEER), "--out", str(out), *args]
    if not wait:
        return subprocess.Popen(cmd, env=env), out
    subprocess.run(cmd, env=env, check=True, timeout=60)
    return json.loads(out.read_text())


def summary_line(out: str) -> dict:
    line = next(x for x in out.splitlines() if x.startswith("recorder: summary "))
    return json.loads(line[len("recorder: summary "):])


def read_counts_rosbags(bag: Path) -> tuple[dict, dict]:
    """Per-topic counts from metadata and from iterating, and the seq list per seq topic."""
    seqs: dict[str, list[int]] = {t: [] for t in SEQ_TOPICS}
    counts: dict[str, int] = {}
    with AnyReader([bag], default_typestore=get_typestore(Stores.EMPTY)) as ar:
        meta_counts = {c.topic: c.msgcount for c in ar.connections}
        for conn, _, raw in ar.messages():
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic in seqs:
                seqs[conn.topic].append(ar.deserialize(raw, conn.msgtype).seq)
    assert counts == {k: v for k, v in meta_counts.items() if v}
    return counts, seqs


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_recorded_counts_match_published(tmp_path, ros_env, sig):
    n = 3000 if sig == signal.SIGINT else 1000
    bag = tmp_path / "bag"
    rec = Recorder(bag, ros_env)
    try:
        pub = run_publisher(tmp_path, ros_env, "--count", str(n), "--rate", "1000",
                            "--wait-subs", "1")
        time.sleep(0.3)
        out = rec.stop(sig)
    finally:
        rec.kill_if_alive()
    assert rec.proc.returncode == 0, out
    assert "error" not in pub, pub
    published = pub["published"]
    summary = summary_line(out)
    assert summary == json.loads((bag / "recorder_summary.json").read_text())
    for t in SEQ_TOPICS:
        rep = summary["topics"][t]["seq"]
        assert (rep["received"], rep["expected"], rep["missing"]) == (n, n, 0), rep
    assert summary["lossless"]

    # rosbags (metadata.yaml + summary) and iteration agree with the publisher's own counts
    counts, seqs = read_counts_rosbags(bag)
    for topic, n_pub in published.items():
        assert counts.get(topic, 0) == n_pub, (topic, counts, published)
    for t in SEQ_TOPICS:
        assert seqs[t] == list(range(n))
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    mcounts = {x["topic_metadata"]["name"]: x["message_count"]
               for x in meta["topics_with_message_count"]}
    for topic, n_pub in published.items():
        assert mcounts[topic] == n_pub
    qos = {x["topic_metadata"]["name"]: x["topic_metadata"]["offered_qos_profiles"]
           for x in meta["topics_with_message_count"]}
    assert qos["/vehicle_state"][0]["reliability"] == "reliable"

    # the mcap library: summary statistics and decoded content equal to the publisher's
    with (bag / "bag_0.mcap").open("rb") as fh:
        r = make_reader(fh, decoder_factories=[DecoderFactory()])
        stats = r.get_summary().statistics
        assert stats.message_count == sum(mcounts.values())
        ys = [(m.seq, m.bogies[0].wheelset_lateral[0], m.speed)
              for _, _, _, m in r.iter_decoded_messages(topics=["/vehicle_state"])]
    k = np.array([y[0] for y in ys])
    assert np.allclose([y[1] for y in ys], 1e-7 * k) and np.allclose([y[2] for y in ys],
                                                                      400 / 3.6 - 1e-4 * k)
    b = bagmod.load(bag)
    assert np.array_equal(b.actuator_command["seq"], np.arange(n))
    assert np.allclose(b.actuator_command["force"][:, 0], 1e3 * np.arange(n))


def test_sigkill_leaves_readable_file(tmp_path, ros_env):
    bag = tmp_path / "bag"
    rec = Recorder(bag, ros_env, "--chunk-size", str(64 * 1024))
    pub, pub_out = run_publisher(tmp_path, ros_env, "--forever", "--rate", "1000",
                                 "--wait-subs", "1", wait=False)
    try:
        rec.wait_for("recorder: subscribed /vehicle_state")
        # a listener of our own tells which states had been published when the recorder died
        with ros_context() as ctx:
            heard = _Published(ctx)
            ex = executor_with(ctx, heard)
            assert spin_until(ex, lambda: heard.source_ns, 30.0), "the listener heard nothing"
            t_end = time.monotonic() + 3.0  # ~3 s of 1 kHz data
            while time.monotonic() < t_end:
                ex.spin_once(timeout_sec=0.02)
            rec.proc.kill()  # SIGKILL: no handler runs, no summary, no metadata.yaml
            rec.proc.wait(timeout=20)
            # reaped: whatever the recorder received was written before this instant
            t_dead_ns = time.time_ns()
            spin_until(ex, lambda: max(heard.source_ns.values()) > t_dead_ns + 200_000_000, 30.0)
            seq_at_kill = heard.newest_before(t_dead_ns)
            heard.destroy_node()
        rec.stop(None)
    finally:
        pub.send_signal(signal.SIGINT)
        pub.wait(timeout=20)
        rec.kill_if_alive()
    assert rec.proc.returncode == -signal.SIGKILL
    published = json.loads(pub_out.read_text())["published"]
    mcap_file = bag / "bag_0.mcap"
    assert not (bag / "metadata.yaml").exists()
    assert not bagmod.has_valid_footer(mcap_file)

    # 1. the mcap library's streaming (non-seeking) reader, in file order
    data = mcap_file.read_bytes()
    n_stream = 0
    vs_seqs = []
    decoder = DecoderFactory()
    try:
        reader = NonSeekingReader(io.BytesIO(data), decoder_factories=[decoder])
        for _, ch, _, m in reader.iter_decoded_messages(log_time_order=False):
            n_stream += 1
            if ch.topic == "/vehicle_state":
                vs_seqs.append(m.seq)
    except EndOfFile:  # where the summary and footer should be
        pass
    assert len(vs_seqs) > 1000, "at least ~1 s of 1 kHz data must have been flushed"
    assert vs_seqs == list(range(len(vs_seqs)))
    # at most one chunk (64 KiB here) or one flush interval (1 s) behind what was published
    # when the recorder died: under one second at the design rate of 1 kHz
    lost = seq_at_kill - vs_seqs[-1]
    print(f"\nrecorder SIGKILLed at state {seq_at_kill}: the file holds states 0..{vs_seqs[-1]}, "
          f"{lost} lost ({lost / 1000:.3f} s at 1 kHz)")
    assert 0 <= lost < 1000
    assert published["/vehicle_state"] >= seq_at_kill

    # 2. our tolerant reader sees the same, 3. repair makes it a complete bag for rosbags
    reports: list = []
    seqs = [m.seq for _, m in bagmod.iter_decoded(bag, ["/vehicle_state"], reports=reports)]
    assert seqs == vs_seqs and not reports[0].complete
    summary = bagmod.repair(bag)
    assert summary["topics"]["/vehicle_state"]["seq"]["missing"] == 0
    counts, rseqs = read_counts_rosbags(bag)
    assert rseqs["/vehicle_state"] == vs_seqs and sum(counts.values()) == n_stream
    assert (bag / "metadata.yaml").is_file() and bagmod.has_valid_footer(mcap_file)
