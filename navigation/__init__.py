"""Navigation: occupancy grids, costmaps, planners, path following, localization, exploration.

Importing the package points numba's cache (the compiled inner loops of the planners, the costmap,
localization and the simulator's laser, all ``njit(cache=True)``) at the user's cache directory,
``~/.cache/gargamel-mission/numba`` (``$XDG_CACHE_HOME``, ``~/Library/Caches`` on macOS,
``%LOCALAPPDATA%`` on Windows), unless ``NUMBA_CACHE_DIR`` is already set: an installed package's
own directory may not be writable, and without a cache every process compiles again (seconds).
"""

import os as _os
import sys as _sys


def numba_cache_dir() -> str:
    """Where numba caches our compiled code: ``$NUMBA_CACHE_DIR``, else the user's cache directory."""
    if _os.environ.get("NUMBA_CACHE_DIR"):
        return _os.environ["NUMBA_CACHE_DIR"]
    home = _os.path.expanduser("~")
    if _sys.platform == "darwin":
        base = _os.path.join(home, "Library", "Caches")
    elif _os.name == "nt":
        base = _os.environ.get("LOCALAPPDATA") or _os.path.join(home, "AppData", "Local")
    else:
        base = _os.environ.get("XDG_CACHE_HOME") or _os.path.join(home, ".cache")
    return _os.path.join(base, "gargamel-mission", "numba")


if not _os.environ.get("NUMBA_CACHE_DIR"):
    _os.environ["NUMBA_CACHE_DIR"] = numba_cache_dir()
    if "numba" in _sys.modules:  # numba read its settings already: tell it too
        from numba.core import config as _config

        if not _config.CACHE_DIR:
            _config.CACHE_DIR = _os.environ["NUMBA_CACHE_DIR"]
