"""Work arrays that a batch evaluation reuses from call to call instead of allocating afresh.

A batch evaluation's temporaries run to a few hundred kilobytes. Allocated and freed on every
call, glibc's malloc hands such blocks back to the kernel (munmap, heap trim) and the next call
faults them back in page by page: on paper-2d at N = 90, 204 page faults per call and twice the
time. Kept in a Workspace, the memory stays mapped whatever the process's malloc settings:
0 faults, 7.9–8.4 against 16.1–16.7 µs/path before (fresh processes taking turns, one BLAS
thread, a loaded machine), as fast as the old glibc tuning (8.2–8.5), which is gone. Nothing
changes in the process on import.
"""

from __future__ import annotations

from threading import get_ident

import numpy as np

#: Most arrays kept per workspace (a few shapes of a few dozen names each) and most bytes; past
#: either, the workspace starts afresh (so many population sizes cannot grow it without bound).
MAX_ARRAYS = 512
MAX_BYTES = 256 << 20


class Workspace:
    """Uninitialised float arrays by (name, shape), created on first use and then reused; one
    set per thread, so that threads sharing an object never share its work arrays.

    An array handed out is valid until the same name and shape is asked for again (in the
    same thread): callers keep it for one call and never return it to their own callers."""

    def __init__(self) -> None:
        self._arrays: dict[tuple[int, str, tuple[int, ...]], np.ndarray] = {}
        self._bytes = 0

    def __call__(self, name: str, shape: tuple[int, ...]) -> np.ndarray:
        """The work array ``name`` of this shape (float64, C order, contents undefined)."""
        key = (get_ident(), name, shape)
        array = self._arrays.get(key)
        if array is None:
            array = np.empty(shape)
            if len(self._arrays) >= MAX_ARRAYS or self._bytes + array.nbytes > MAX_BYTES:
                self._arrays.clear()
                self._bytes = 0
            self._arrays[key] = array
            self._bytes += array.nbytes
        return array

    def __getstate__(self) -> dict:
        """Pickled empty: work arrays are no state worth shipping to another process."""
        return {"_arrays": {}, "_bytes": 0}


def work_array(work: Workspace | None, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """The work array ``name`` of ``work``, or a new array without a workspace."""
    return np.empty(shape) if work is None else work(name, shape)
