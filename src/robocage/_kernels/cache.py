"""Invalidation of numba's cached kernels across modules."""

from __future__ import annotations

import hashlib
from pathlib import Path

__all__ = ["drop_stale_caches"]


def drop_stale_caches(here: Path | None = None, cache: Path | None = None) -> None:
    """Delete numba's cached kernels of this package when any kernel source changed.

    numba re-compiles a cached function only when its own file changes, not when a
    function it calls (inlined from another module here) does; a stale cache would run
    old code. The stamp is a digest of every kernel source. Best effort: a read-only
    install leaves the caches to numba. ``here``: the kernel directory (this package's by
    default); ``cache``: numba's cache folder of its kernels (``here / "__pycache__"`` by
    default; under ``NUMBA_CACHE_DIR`` when that is set).
    """
    here = Path(__file__).parent if here is None else here
    cache = here / "__pycache__" if cache is None else cache
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sorted(here.glob("*.py"))))
    stamp = cache / "robocage-kernels.stamp"
    try:
        if stamp.read_text() == digest.hexdigest():
            return
    except OSError:  # no stamp yet: caches of unknown sources
        pass
    try:
        for f in cache.glob("*.nb[ic]"):
            f.unlink(missing_ok=True)
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        stamp.write_text(digest.hexdigest())
    except OSError:
        pass

