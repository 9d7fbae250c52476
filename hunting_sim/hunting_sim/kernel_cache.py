"""Where numba keeps the compiled model kernels, keyed by the kernels' own source.

numba's on-disk cache (``cache=True``) checks only the source file of the function it
compiled, not the files of the functions it inlined or called: after an edit of
``flange.py``, a cached ``hv3`` kernel would silently keep the old flange force. So the cache
directory is named after a hash of every kernel source (hunting_sim and the control law); a
change anywhere gives a fresh directory and a clean compile. A user's own ``NUMBA_CACHE_DIR``
is respected.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

__all__ = ['kernel_sources_digest', 'configure_numba_cache']


def _kernel_sources() -> list[Path]:
    here = Path(__file__).resolve().parent
    files = sorted(here.glob('*.py'))
    law = here.parent.parent / 'hunting_control' / 'hunting_control' / 'control_law.py'
    try:  # installed (not source) layout: find the law through its package
        import importlib.util
        spec = importlib.util.find_spec('hunting_control.control_law')
        if spec is not None and spec.origin:
            law = Path(spec.origin)
    except (ImportError, ValueError):
        pass
    return files + ([law] if law.is_file() else [])


def kernel_sources_digest() -> str:
    h = hashlib.sha256()
    for f in _kernel_sources():
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:16]


def configure_numba_cache() -> str | None:
    """Point numba's cache at a directory named by the kernel-source digest (returns it)."""
    if os.environ.get('NUMBA_CACHE_DIR'):
        return None
    base = Path(os.environ.get('XDG_CACHE_HOME') or Path.home() / '.cache')
    path = base / 'hunting-control' / 'numba' / kernel_sources_digest()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None  # read-only home: numba falls back to __pycache__ beside the sources
    import sys
    if 'numba' in sys.modules:  # numba read its environment already: set its config
        sys.modules['numba'].config.CACHE_DIR = str(path)
    else:  # numba is not loaded yet (it takes ~0.5 s): it will read this when it is
        os.environ['NUMBA_CACHE_DIR'] = str(path)
    return str(path)
