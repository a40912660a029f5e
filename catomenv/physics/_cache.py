"""Invalidate Numba's on-disk cache of this package when any of its sources changes.

Numba's ``cache=True`` keys a cached kernel on the source file of the function itself,
not on the files of the functions it calls (inlined across modules), so editing
``contact.py`` would leave a stale ``run_steps`` from ``step.py`` in the cache. On import,
a hash of all ``*.py`` files here is compared with the one stored next to the cache; on a
mismatch the cached kernels of this package are deleted (they recompile on first use).
"""

from __future__ import annotations

import hashlib
from pathlib import Path


def invalidate_stale_cache() -> bool:
    """Delete this package's Numba cache files if the sources changed; True if deleted."""
    here = Path(__file__).parent
    h = hashlib.sha256()
    for p in sorted(here.glob("*.py")):
        h.update(p.name.encode())
        h.update(p.read_bytes())
    digest = h.hexdigest()
    cache = here / "__pycache__"
    stamp = cache / "catomenv_physics_sources.sha256"
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    removed = False
    try:
        cache.mkdir(exist_ok=True)
        for p in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            try:
                p.unlink()
                removed = True
            except OSError:
                pass
        stamp.write_text(digest)
    except OSError:  # read-only install: Numba then falls back to its own cache checks
        pass
    return removed
