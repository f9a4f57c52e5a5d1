"""BLAS in the Lemke solver: every product through scipy's BLAS, and on one thread.

All matrix products go through scipy's BLAS (:func:`_matmul`), never numpy's: the two
wheels bundle separate OpenBLAS builds whose thread pools would otherwise compete for
the cores.

**BLAS threads** (:func:`_one_blas_thread`). For ``_ONE_BLAS_THREAD_MIN_N <= n <
_THREADED_BLAS_MIN_N`` (64 to 1000), and for every n >= 64 while the machine is busy
(other processes runnable: as many runnable tasks as cores), every loaded BLAS is
limited to one thread for the whole solve (``threadpoolctl``; the caller's setting is
restored after it). A pivot is a chain of dependent BLAS-2 calls whose threads cost
more to wake than they save at moderate n, and badly so under load: on 2 busy cores the
dense path at n = 500 took 1.09 s with the default threads against 0.041 s with one. On
an idle 2-core machine the caller's threads win from n = 1000 on (measured, n = 1000 /
2000 / 3000: 0.19 / 0.97 / 5.2 s with two threads against 0.29 / 1.8 / 10.5 s with
one), so they are kept there. The controller is made once, so entering the limit costs
~10 us; the limit is process-wide while a solve runs.
"""

from __future__ import annotations

import contextlib
import os

import numpy as np
import numpy.typing as npt
from scipy.linalg import blas
from threadpoolctl import ThreadpoolController

_ONE_BLAS_THREAD_MIN_N = 64  # from this n on, BLAS runs on one thread during a solve ...
_THREADED_BLAS_MIN_N = 1000  # ... up to this n, unless the machine is busy


def _matmul(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """``a @ b`` (b a vector or a matrix) through scipy's BLAS, without copying ``a``.

    numpy and scipy wheels each bundle an OpenBLAS with its own thread pool. Calling
    numpy's between scipy's ``dger`` calls keeps both pools spinning on the same cores
    and makes every pivot two to three times slower, so the solver uses scipy's only.
    """
    if a.shape[0] == 0 or a.shape[1] == 0 or b.size == 0:
        return np.zeros((a.shape[0],) + b.shape[1:])
    if a.flags.f_contiguous:
        a_f, trans = a, False
    elif a.flags.c_contiguous:
        a_f, trans = a.T, True
    else:
        a_f, trans = np.asfortranarray(a), False
    if b.ndim == 1:
        return blas.dgemv(1.0, a_f, b, trans=trans)
    return blas.dgemm(1.0, a_f, b, trans_a=trans)


_blas_controller: ThreadpoolController | None = None


def _one_blas_thread(n: int) -> contextlib.AbstractContextManager:
    """Limit every loaded BLAS (numpy's and scipy's OpenBLAS) to one thread, if ``n`` is big.

    The pivots are chains of small, dependent BLAS-2 calls (dger, dgemv): OpenBLAS'
    threads cost more to wake and synchronize than they save, and under load from other
    processes they were 2 to 25 times slower than one thread (n = 500 dense: 1.09 s
    against 0.041 s on 2 busy cores). ``threadpoolctl`` limits them for the whole solve
    and restores the caller's setting after it. The controller that finds the libraries
    is made once (about 0.3 ms), so entering the limit costs about 10 us; below
    ``_ONE_BLAS_THREAD_MIN_N`` nothing is done (BLAS does not thread such small calls).
    From ``_THREADED_BLAS_MIN_N`` on, the caller's threads are kept unless the machine is
    busy (:func:`_machine_busy`): on idle cores they are faster there (the module
    docstring has the numbers). The limit is process-wide
    while it lasts: BLAS calls of other Python threads during a solve also run on one
    thread.
    """
    global _blas_controller
    if n < _ONE_BLAS_THREAD_MIN_N or (n >= _THREADED_BLAS_MIN_N and not _machine_busy()):
        return contextlib.nullcontext()
    if _blas_controller is None:
        _blas_controller = ThreadpoolController()
    return _blas_controller.limit(limits=1, user_api="blas")


def _machine_busy() -> bool:
    """True if other processes keep the cores busy now.

    On Linux from the number of runnable tasks now (``/proc/loadavg``, this process
    included): busy when it reaches the number of cores. The load averages would lag
    (a minute after heavy work they still read busy); elsewhere the 1-minute average
    above the number of cores less a half is used.
    """
    cores = os.cpu_count() or 1
    try:
        with open("/proc/loadavg") as status:
            running = int(status.read().split()[3].split("/")[0])
        return running >= cores
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.getloadavg()[0] > cores - 0.5
    except (AttributeError, OSError):  # not available on this platform
        return True
