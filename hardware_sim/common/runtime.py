"""Process settings that make the station's Python systems fast.

glibc's ``malloc`` returns freed memory at the top of the heap to the OS once more than
``M_TRIM_THRESHOLD`` (128 kB) is free. MultibodyPlant's contact step allocates and frees
large temporary buffers every step, so the heap is trimmed at every step and the small
allocations of the next Python callback (numpy temporaries) page-fault the memory back
in: measured, 20 small numpy operations in a 500 Hz LeafSystem took 105 us instead of
10 us. Raising the trim threshold and keeping a top pad removes that (22 us). This is a
process-wide setting, applied once by :func:`hardware_sim.pinch.station.build_station`; it
only changes when memory goes back to the OS, never what is computed.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys

__all__ = ["tune_allocator"]

_M_TRIM_THRESHOLD = -1
_M_TOP_PAD = -2
_TUNED = False


def tune_allocator() -> bool:
    """Stop glibc from trimming the heap after every plant step; True if applied."""
    global _TUNED
    if _TUNED:
        return True
    if not sys.platform.startswith("linux"):
        return False
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False  # not glibc (e.g. musl): nothing to tune
    ok = mallopt(_M_TRIM_THRESHOLD, 1 << 30) == 1 and mallopt(_M_TOP_PAD, 64 << 20) == 1
    _TUNED = ok
    return ok
