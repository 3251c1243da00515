"""The detector's numerical libraries kept to one thread.

The detector works on arrays of a few hundred to a few thousand rows (plane fits, the
sub-pixel refinements, the force-closure batches), where OpenBLAS's worker threads save
nothing and cost a hand-over per product; and on a machine whose cores other work shares,
a worker that is not running when a product starts delays the whole frame (seen here: 2-3
ms of a 20 ms frame in the median, and most of the slow frames, with the other core busy).
The three nodes call :func:`single_threaded_blas` once at start (the planner's batched
configuration search and the simulator's arrays are of the same sizes, and three processes
each with a helper per core oversubscribe two cores); the detector benches' workers do the
same, so that they time what the node runs.
"""
from __future__ import annotations


def single_threaded_blas() -> bool:
    """Limit every BLAS library loaded in this process (numpy's, scipy's) to one thread,
    for the rest of the process; False when threadpoolctl finds none to limit."""
    import numpy  # noqa: F401 (loads numpy's OpenBLAS, so that it is found)
    from threadpoolctl import threadpool_info, threadpool_limits
    threadpool_limits(limits=1, user_api='blas')
    return any(library['user_api'] == 'blas' for library in threadpool_info())
