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
from concurrent.futures import ProcessPoolExecutor
from typing import Callable, Optional, Sequence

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


def run_jobs(fn: Callable, jobs: Sequence, workers: int,
             on_result: Optional[Callable] = None) -> list:
    """``[fn(job) for job in jobs]`` with a progress bar: in this process when ``workers <= 1``
    or there is one job, else in a pool of ``workers`` processes that die with this one
    (:func:`die_with_parent`); results in job order. ``on_result(result)`` is called in this
    process as each result arrives (e.g. to record finished work incrementally)."""
    from mmengine.utils import ProgressBar
    bar, results = ProgressBar(len(jobs)), []
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            results.append(fn(job))
            if on_result is not None:
                on_result(results[-1])
            bar.update()
    else:
        with ProcessPoolExecutor(workers, initializer=die_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            for res in pool.map(fn, jobs):
                results.append(res)
                if on_result is not None:
                    on_result(res)
                bar.update()
    print()
    return results
