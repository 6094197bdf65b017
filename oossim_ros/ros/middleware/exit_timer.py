"""A delayed ``_exit(code)`` that fires even while the main thread holds the GIL.

Releasing the middleware (rcl_node_fini → Fast DDS participant deletion) can deadlock
inside C++ with the GIL held, so no Python thread can run to end the process. A POSIX
timer with ``SIGEV_THREAD`` makes libc start a thread that calls ``_exit(sigev_value)``
directly: no Python code, no GIL. Linux/glibc only.

Used by ``teardown`` (see there for the hang it bounds and when to delete both).
"""

from __future__ import annotations

import ctypes
import ctypes.util

CLOCK_MONOTONIC = 1
SIGEV_THREAD = 2


class _Sigevent(ctypes.Structure):
    # struct sigevent (64 bytes): sigev_value, sigev_signo, sigev_notify, then the
    # SIGEV_THREAD members (function, attributes) padded to 48 bytes
    _fields_ = [('sigev_value', ctypes.c_void_p), ('sigev_signo', ctypes.c_int),
                ('sigev_notify', ctypes.c_int), ('sigev_notify_function', ctypes.c_void_p),
                ('sigev_notify_attributes', ctypes.c_void_p),
                ('_pad', ctypes.c_int * 8)]


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [('it_interval', _Timespec), ('it_value', _Timespec)]


def arm_exit(seconds: float, code: int) -> bool:
    """The process exits with ``code`` after ``seconds`` (no way back). Never raises:
    False if the timer could not be armed."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library('c') or 'libc.so.6', use_errno=True)
        exit_address = ctypes.cast(libc._exit, ctypes.c_void_p).value
        ev = _Sigevent(sigev_value=code & 0xFF, sigev_notify=SIGEV_THREAD,
                       sigev_notify_function=exit_address)
        timer = ctypes.c_void_p()
        if libc.timer_create(CLOCK_MONOTONIC, ctypes.byref(ev), ctypes.byref(timer)):
            return False
        whole = int(seconds)
        spec = _Itimerspec(it_value=_Timespec(whole, int((seconds - whole) * 1e9)))
        return libc.timer_settime(timer, 0, ctypes.byref(spec), None) == 0
    except (AttributeError, OSError):
        return False
