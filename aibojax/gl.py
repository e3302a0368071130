"""Pick MuJoCo's offscreen GL backend before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, at import, and with ``egl`` set but no libEGL present
the import itself fails. ``choose_offscreen_gl`` sets ``egl`` or ``osmesa`` only where
that library is found, and leaves the variable alone where the user set it.
"""

from __future__ import annotations

import ctypes.util
import os


def choose_offscreen_gl() -> str | None:
    """Set ``MUJOCO_GL`` to a backend whose library exists; returns the choice (or None)."""
    if "MUJOCO_GL" in os.environ:
        return os.environ["MUJOCO_GL"]
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = backend
            return backend
    return None
