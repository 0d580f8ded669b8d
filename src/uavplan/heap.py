"""Keep freed heap memory in the process (glibc), so batch evaluations do not page-fault.

An explicit opt-in, called by the command line's and the benchmarks' entry points only:
importing uavplan or building its objects never changes process state.

A batch evaluation allocates and frees temporaries of a few hundred kilobytes. With glibc's
default adaptive thresholds the freed memory is often handed back to the kernel (heap trim or
munmap), and the next evaluation faults it back in page by page: measured on paper-2d at N = 90,
218 page faults and about 2× the time of the threat term per call. Pinning the thresholds at
the values glibc's own adaptation ends at (mmap 32 MiB, trim 64 MiB) removes that.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

#: mallopt parameter numbers (glibc malloc.h).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
MMAP_THRESHOLD = 32 << 20
TRIM_THRESHOLD = 64 << 20
_done = False


def retain_freed_memory() -> bool:
    """Pin glibc's mmap and trim thresholds once per process; False where there is no glibc."""
    global _done
    if _done:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # musl or another libc without mallopt
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    _done = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _done
