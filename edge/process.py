"""How a command's process ends: flush, then exit at once, without the interpreter's finalisation.

When a command's ``main`` returns, other threads may still be inside native code: a daemon thread
in an OpenCV decode of the next replay frame (the daemon's capture, the bench's overlapped capture,
the overlay, the recorder), or one of Zenoh's Rust threads about to call back into Python.
Python's finalisation ends a thread that then asks for the GIL with a forced unwind that neither
OpenCV's C++ bindings nor Rust frames survive ("terminate called without an active exception",
"FATAL: exception not rethrown": SIGABRT; PyO3's pull request 4874 describes the Rust case), so the
documented exit status would be lost. Each console command therefore leaves through
:func:`run_command`.

Examples
--------
>>> import subprocess, sys
>>> code = "from edge.process import run_command; run_command(lambda: 3)"
>>> subprocess.run([sys.executable, "-c", code]).returncode
3
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys
from collections.abc import Callable
from typing import NoReturn

EXIT_INTERRUPTED = 130  # 128 + SIGINT, as a shell reports it


def leave(rc: int) -> NoReturn:
    """Flush the logs and the standard streams, then end the process with status ``rc`` at once."""
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(rc)


def _status(e: SystemExit) -> int:
    if e.code is None:
        return 0
    if isinstance(e.code, int):
        return e.code
    print(e.code, file=sys.stderr)
    return 1


def run_command(main: Callable[[], int], prog: str | None = None) -> NoReturn:
    """Run a command's ``main`` and :func:`leave` with its status (``SystemExit`` from argparse
    keeps its code; Ctrl-C is one line and status 130, not a traceback)."""
    try:
        rc = main()
    except SystemExit as e:
        rc = _status(e)
    except KeyboardInterrupt:
        print(f"{prog or os.path.basename(sys.argv[0])}: interrupted", file=sys.stderr)
        rc = EXIT_INTERRUPTED
    leave(rc)
