"""Fast DDS shared memory left by killed processes: removed with Fast DDS's own cleaner
(docs/reliability.md, 'Shared memory after a kill')."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

_FASTDDS_CLI = Path(sys.prefix) / "tools" / "fastdds" / "fastdds.py"


def clean_dead_shm() -> str:
    """Run ``fastdds shm clean`` (segments of dead processes only); its summary, one line."""
    if not _FASTDDS_CLI.is_file():
        return f"fastdds shm clean: not run ({_FASTDDS_CLI} not found)"
    try:
        out = subprocess.run([sys.executable, str(_FASTDDS_CLI), "shm", "clean"],
                             capture_output=True, text=True, timeout=120)
    except (OSError, subprocess.TimeoutExpired) as e:
        return f"fastdds shm clean: failed ({e})"
    lines = [ln.strip() for ln in out.stdout.splitlines() if "cleaned" in ln or "in use" in ln]
    return "fastdds shm clean: " + (", ".join(lines) or f"exit {out.returncode}")
