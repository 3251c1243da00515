"""glibc malloc settings for the nodes' allocation patterns (no-ops without glibc).

By default glibc serves blocks of 128 KiB and more by mmap until one is freed, then raises
that threshold to the largest block freed so far and serves such blocks from its heaps,
which it trims back to the system whenever more than twice that threshold is free at the top.
The two nodes with large temporaries need opposite fixes of that adaptation:

- the planner's captures make them in the executor's threads, where they left the heaps
  fragmented: :func:`map_large_blocks`;
- the detector makes and frees a frame's worth (megabytes) every frame in one thread, and
  glibc gave them back and faulted them in again each frame: :func:`keep_heap_pages`.

The planner also gives back the free pages inside its heaps after each capture
(:func:`release_free_pages`): glibc trims only a heap's top by itself.
"""
from __future__ import annotations

import ctypes

M_TRIM_THRESHOLD = -1  # mallopt parameters (malloc.h)
M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD_BYTES = 128 * 1024  # glibc's default before it adapts
HEAP_MMAP_THRESHOLD_BYTES = 32 << 20  # glibc's largest adapted threshold (64-bit)
HEAP_TRIM_THRESHOLD_BYTES = 64 << 20  # free memory a heap keeps at its top


def _libc_function(name: str):
    """The C library's function ``name``; None without one (not glibc)."""
    try:
        return getattr(ctypes.CDLL(None), name)
    except (OSError, AttributeError):
        return None


def _mallopt(*settings: tuple[int, int]) -> bool:
    """Apply (parameter, value) settings; False where there is no ``mallopt``."""
    mallopt = _libc_function('mallopt')
    if mallopt is None:
        return False
    return all([bool(mallopt(parameter, value)) for parameter, value in settings])


def map_large_blocks() -> bool:
    """Serve blocks of :data:`MMAP_THRESHOLD_BYTES` and more by mmap, returned to the system
    when freed.

    In a planner soak the free memory in the heaps grew from 3 to 12 MB in 13 minutes of
    captures, and kept growing, with glibc's adaptive threshold.
    """
    return _mallopt((M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES))


def keep_heap_pages() -> bool:
    """Serve blocks below :data:`HEAP_MMAP_THRESHOLD_BYTES` from the heap, and trim it only
    when more than :data:`HEAP_TRIM_THRESHOLD_BYTES` is free at its top.

    In a detector soak at 10 Hz glibc's adaptive thresholds trimmed the heap about four
    times a frame: about 970 page faults (4 MB) per frame to get it back, 2 ms of system
    time. Larger blocks (a hostile 8000 x 8000 frame) are still mmapped and returned.
    """
    return _mallopt((M_MMAP_THRESHOLD, HEAP_MMAP_THRESHOLD_BYTES),
                    (M_TRIM_THRESHOLD, HEAP_TRIM_THRESHOLD_BYTES))


def release_free_pages() -> bool:
    """Give the whole free pages in all malloc arenas back to the system (``malloc_trim``);
    True when some were given back.

    The planner's executor threads each have an arena; a capture's temporaries leave free
    memory between live blocks there, which glibc's own trimming (of a heap's top) never
    returns. Over 200 soak trials the planner then grew 4.0 % instead of 4.6-5.1 %.
    """
    malloc_trim = _libc_function('malloc_trim')
    return malloc_trim is not None and bool(malloc_trim(0))
