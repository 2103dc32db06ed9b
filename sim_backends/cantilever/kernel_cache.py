"""Where the compiled model kernel is cached, and a word on stderr while it first compiles.

The numba kernel (_kernel.py) takes ~20 s to compile. numba's `cache=True` would write next to
the source, which fails in a read-only installation (and then every process, every dask worker,
compiles again). So the cache goes to a per-user cache folder (platformdirs' user cache dir,
e.g. ~/.cache/afm-airstream-rig/numba on Linux), unless the user chose one with
NUMBA_CACHE_DIR. numba reads `numba.config.CACHE_DIR` when a function is decorated, so
`configure()` must run before _kernel.py decorates its functions: _kernel.py calls it first.

Only the very first process of a user (per source version) pays; it says so on stderr.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

APP_NAME = "afm-airstream-rig"
_announced = False


def cache_dir() -> Path:
    """The folder numba caches the kernel in (NUMBA_CACHE_DIR if the user set it)."""
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen:
        return Path(chosen)
    import platformdirs

    return Path(platformdirs.user_cache_dir(APP_NAME)) / "numba"


def configure() -> Path:
    """Point numba's cache at `cache_dir()` (created); returns it."""
    import numba

    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(folder)
    # child processes (dask workers started by this one) find the same cache
    os.environ.setdefault("NUMBA_CACHE_DIR", str(folder))
    return folder


def _index_exists(dispatcher) -> bool:
    """Whether numba has a cache index for this function (numba's own file, read only)."""
    try:
        return Path(dispatcher._cache._cache_file._index_path).exists()
    except AttributeError:  # another numba layout: we cannot tell, assume it compiles
        return False


def announce_first_compilation(dispatcher, stream=None) -> None:
    """Say on stderr, once per process, that the kernel compiles now (and where it caches).

    Called before the first call of the compiled kernel; silent when the cache has it or
    when this process already has it compiled.
    """
    global _announced
    if _announced or dispatcher.signatures or _index_exists(dispatcher):
        _announced = True
        return
    _announced = True
    stream = sys.stderr if stream is None else stream
    print(
        f"cantilever model: compiling the numba kernel (about 20 s, once per user; "
        f"cached in {cache_dir()})",
        file=stream,
        flush=True,
    )


class CompilationTimer:
    """Context manager that reports how long the first compilation took (if announced)."""

    def __init__(self, dispatcher, stream=None) -> None:
        self._dispatcher = dispatcher
        self._stream = stream
        self._cold = False
        self._start = 0.0

    def __enter__(self) -> CompilationTimer:
        self._cold = not _announced and not self._dispatcher.signatures
        if self._cold:
            self._cold = not _index_exists(self._dispatcher)
            announce_first_compilation(self._dispatcher, self._stream)
        self._start = time.perf_counter()
        return self

    def __exit__(self, *exc) -> None:
        if self._cold and exc[0] is None:
            stream = sys.stderr if self._stream is None else self._stream
            elapsed = time.perf_counter() - self._start
            print(f"cantilever model: kernel compiled in {elapsed:.1f} s", file=stream, flush=True)
