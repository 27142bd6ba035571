"""Worker processes that end with their parent (no orphans after a SIGKILL of the parent).

``ProcessPoolExecutor(n, initializer=die_with_parent, initargs=(os.getpid(),))``: each worker
asks the Linux kernel (``prctl(PR_SET_PDEATHSIG, SIGKILL)``) to be killed when its parent
dies, and exits at once if the parent is already gone. On other systems the request is not
available and the function only does the second check (documented limit).
"""
import ctypes
import os
import signal
import sys

PR_SET_PDEATHSIG = 1


def die_with_parent(parent_pid: int) -> None:
    """Pool initializer: end this worker when the process ``parent_pid`` dies."""
    if sys.platform.startswith('linux'):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # the parent died before the request took effect
        os._exit(1)
