"""Injected faults at the points of the write path, for the crash and full-disk tests (as
SQLite's tests crash it at every write): every file written by the output policy
(:mod:`fmu_framework.atomic`) passes three points, in order:

1. ``made``: its temporary file exists, empty;
2. ``written``: the temporary file holds the whole content, not yet renamed;
3. ``renamed``: the file is in place.

The environment variable ``SNAKE_COSIM_FAULT`` (unset: no fault, and a point costs one lookup)
selects what happens there, counting the points of every process of one command (a sweep's
workers too) in the file COUNTER, under an fcntl lock:

* ``count:COUNTER``: only count;
* ``kill@K:COUNTER``: at the K-th point, SIGKILL to the process group (the command and its
  workers die at once, as at a power cut or an OOM kill of the group);
* ``enospc@K:COUNTER``: at the K-th point (``made`` or ``written``), the write fails with
  ENOSPC, "No space left on device", as on a full disk.

A sweep's variant passes one more point as it starts in its worker, ``variant`` (counted apart,
by these modes only):

* ``die@K:COUNTER``: the worker that starts the K-th variant kills itself (SIGKILL), once;
* ``die-when@TEXT``: a worker kills itself whenever it starts a variant whose values (as JSON)
  contain TEXT: a variant that always kills its worker.
"""
from __future__ import annotations

import errno
import os
import signal

#: the environment variable that selects a fault
FAULT = "SNAKE_COSIM_FAULT"


def _count(counter: str) -> int:
    """The points passed so far by this command's processes, this one included."""
    import fcntl
    with open(counter, "a+") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        f.seek(0)
        passed = int(f.read().strip() or 0) + 1
        f.seek(0)
        f.truncate()
        f.write(str(passed))
        f.flush()
    return passed


def fault_point(stage: str, where: str) -> None:
    """Point ``stage`` of the write of the file ``where``, or of the start of the variant
    ``where`` (its values as JSON) for ``variant`` (module docstring)."""
    spec = os.environ.get(FAULT)
    if not spec:
        return
    if spec.startswith("die-when@"):                # its TEXT may hold any character
        if stage == "variant" and spec.removeprefix("die-when@") in where:
            os.kill(os.getpid(), signal.SIGKILL)
        return
    what, _, counter = spec.partition(":")
    mode, _, at = what.partition("@")
    if (stage == "variant") != (mode == "die"):   # each mode counts its own points
        return
    passed = _count(counter)
    if mode == "count" or passed != int(at):
        return
    if mode == "die":
        os.kill(os.getpid(), signal.SIGKILL)
    if mode == "kill":
        os.killpg(os.getpgrp(), signal.SIGKILL)
    if mode == "enospc" and stage != "renamed":
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), where)
