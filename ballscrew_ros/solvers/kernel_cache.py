# SPDX-License-Identifier: Apache-2.0
"""numba's on-disk cache of the compiled kernels, kept honest across source edits.

numba keys a cached function on the stamp of its own source file only. A kernel that compiles a
function of another module into itself (solvers/fast.py's drive period runs
axis/cascade.py's ``cascade_cycle``) keeps the old machine code after that module is edited:
seen, the fast backend stepping the old cascade while the reference stepped the new one, even
after touching fast.py. So the digest of every source the kernels compile is kept beside the
cache, and when it differs the cached kernels of those sources are dropped (numba compiles them
again on first use). Only numba's in-tree cache (``__pycache__`` beside the sources, the case of
a source checkout or an editable install) is looked after: an installed package's sources do
not change under it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

#: the marker, in the kernels' __pycache__: the digest their cached machine code was built from
DIGEST_NAME = "ballscrew_kernels.sha256"


def sources_digest(sources: list[Path]) -> str:
    """SHA-256 over the sources' bytes, in the given order."""
    h = hashlib.sha256()
    for path in sources:
        h.update(path.read_bytes())
    return h.hexdigest()


def drop_stale(sources: list[Path]) -> bool:
    """Drop the in-tree numba cache files of ``sources`` (``<stem>.*.nbi``/``.nbc`` in each
    one's ``__pycache__``) unless the digest the cache was built from is theirs; record their
    digest. True if anything was dropped. A read-only tree is left alone (numba then caches
    elsewhere, for sources that do not change)."""
    marker = sources[0].parent / "__pycache__" / DIGEST_NAME
    digest = sources_digest(sources)
    try:
        if marker.read_text().strip() == digest:
            return False
    except OSError:
        pass  # no marker yet: whatever is cached was built from unknown sources
    dropped = False
    try:
        for source in sources:
            for stale in (source.parent / "__pycache__").glob(f"{source.stem}.*.nb[ic]"):
                stale.unlink(missing_ok=True)
                dropped = True
        marker.parent.mkdir(exist_ok=True)
        marker.write_text(digest + "\n")
    except OSError:
        return dropped
    return dropped
