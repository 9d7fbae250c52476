"""hunting_sim: railway vehicle models for hunting stability, and the simulator node."""

from .kernel_cache import configure_numba_cache as _configure_numba_cache

_configure_numba_cache()
