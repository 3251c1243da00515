"""The nodes' glibc malloc settings, each in a fresh interpreter (they are process-wide)."""
import subprocess
import sys

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith('linux'), reason='glibc allocator')

MMAPPED_AFTER_A_LARGER_FREE = """
import ctypes, sys
import numpy as np
from grasp_vision import allocator
class Info(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in (
        'arena ordblks smblks hblks hblkhd usmblks fsmblks uordblks fordblks keepcost').split()]
libc = ctypes.CDLL(None)
libc.mallinfo2.restype = Info
if sys.argv[1] == 'set':
    assert allocator.map_large_blocks()
larger = np.ones(4 << 20, np.uint8)
del larger  # by default glibc now serves blocks up to 4 MiB from its heaps
before = libc.mallinfo2().hblkhd
block = np.ones(1 << 20, np.uint8)
print(libc.mallinfo2().hblkhd - before)
"""

FAULTS_PER_FRAME = """
import resource, sys
import numpy as np
from grasp_vision import allocator
if sys.argv[1] == 'set':
    assert allocator.keep_heap_pages()
block = np.ones(1 << 20, np.uint8)
del block  # by default glibc now keeps blocks below 1 MiB in its heap, trimmed above 2 MiB free
faults = []
for _ in range(5):  # frames, each making and freeing ~10 MB of temporaries
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    temporaries = [np.ones(600_000, np.uint8) for _ in range(16)]
    del temporaries
    faults.append(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)
print(*faults)
"""

FREED_BETWEEN_LIVE_BLOCKS = """
import os, sys, threading
from grasp_vision import allocator
def resident_kb():
    with open('/proc/self/statm') as stream:
        return int(stream.read().split()[1]) * os.sysconf('SC_PAGE_SIZE') // 1024
kept = []
def capture():  # in a thread of its own, as in the executor: its own malloc arena
    blocks = [bytearray(4000) for _ in range(5000)]
    kept.extend(blocks[::50])  # a live block every 200 kB keeps the freed ones between them
worker = threading.Thread(target=capture)
worker.start()
worker.join()
before = resident_kb()
released = allocator.release_free_pages() if sys.argv[1] == 'set' else False
print(before - resident_kb(), int(released))
"""


def _run(script: str, mode: str) -> list[int]:
    done = subprocess.run([sys.executable, '-c', script, mode], capture_output=True, text=True,
                          check=True)
    return [int(word) for word in done.stdout.split()]


def test_the_planner_keeps_large_blocks_out_of_the_heaps():
    """``map_large_blocks`` (called by the planner's main) makes a 1 MiB block mmapped even
    after a larger one was freed; glibc's default would take it from a heap, where the
    captures' temporaries fragmented the memory (soak)."""
    mapped = [_run(MMAPPED_AFTER_A_LARGER_FREE, mode)[0] for mode in ('default', 'set')]
    assert mapped[0] == 0 and mapped[1] >= 1 << 20


def test_the_detector_keeps_a_frames_temporaries_in_its_heap():
    """``keep_heap_pages`` (called by the detector's main): the pages of a frame's
    temporaries are faulted in once; by default glibc trims them at the end of every frame
    and faults them in again (about 2 400 pages a frame here)."""
    default, kept = (_run(FAULTS_PER_FRAME, mode) for mode in ('default', 'set'))
    pages = 16 * 600_000 // 4096
    assert min(default[1:]) > pages // 2
    assert kept[0] > pages // 2 and max(kept[1:]) < pages // 20


def test_the_planner_gives_back_the_free_pages_a_capture_left_in_its_arena():
    """``release_free_pages`` (after each capture): of 20 MB freed between live blocks in a
    thread's arena it gives back most; glibc by itself gives back none of it."""
    default, released = (_run(FREED_BETWEEN_LIVE_BLOCKS, mode) for mode in ('default', 'set'))
    assert default[0] < 1000 and default[1] == 0
    assert released[0] > 15_000 and released[1] == 1
