"""The loaded systems :func:`cosim.master.simulate` keeps between calls, per archive (most
recently used last, at most KEEP_LOADED; freed at interpreter exit)."""
from __future__ import annotations

import atexit
import threading

from .loaded import LoadedSystem
from .system import SystemInfo, archive_key

#: loaded systems kept between calls of simulate(), per archive (most recently used last)
KEEP_LOADED = 4
_idle: dict = {}
_idle_lock = threading.Lock()


def take_loaded(system: SystemInfo) -> LoadedSystem:
    """The kept LoadedSystem of ``system``'s archive (taken out of the pool), or a new one."""
    with _idle_lock:
        loaded = _idle.pop(archive_key(system.path), None)
    return loaded if loaded is not None else LoadedSystem(system)


def keep_loaded(loaded: LoadedSystem) -> None:
    """Put ``loaded`` (if it holds instances) back into the pool, freeing the least recently
    used past KEEP_LOADED."""
    if not loaded.instances:
        return
    with _idle_lock:
        key = archive_key(loaded.system.path)
        old = _idle.pop(key, None)
        _idle[key] = loaded
        evicted = [old] if old is not None else []
        while len(_idle) > KEEP_LOADED:
            evicted.append(_idle.pop(next(iter(_idle))))
    for other in evicted:
        other.close()


def release_loaded() -> None:
    """Free every loaded system simulate() keeps (also done at interpreter exit)."""
    with _idle_lock:
        loaded = list(_idle.values())
        _idle.clear()
    for item in loaded:
        item.close()


atexit.register(release_loaded)
