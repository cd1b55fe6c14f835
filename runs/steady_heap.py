"""Give an offline timing harness the heap the running pipeline has (issue 19 notes, docs/speed.md).

A harness that loads hundreds of cached masks first never frees a large block, so glibc's malloc keeps
its mmap threshold at 128 KiB and serves every per-mask array of the row stage with fresh pages: about
1,200 minor page faults and 4 ms of kernel time per mask on the dev machine, ~30 % on top of what the
stage costs inside the pipeline, where the freed frame buffers raise the threshold after the first
frames (0-1 faults per frame in steady state). Call :func:`steady_heap` before timing.
"""

from __future__ import annotations

import ctypes
import ctypes.util

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3


def steady_heap() -> bool:
    """glibc only: blocks up to 32 MiB from the heap, and up to 256 MiB of free heap kept; False elsewhere."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None)
        if not hasattr(libc, "gnu_get_libc_version"):
            return False
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, 32 << 20) == 1 and libc.mallopt(_M_TRIM_THRESHOLD, 256 << 20) == 1)
    except (OSError, AttributeError):
        return False
