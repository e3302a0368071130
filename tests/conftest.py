"""Test configuration: CPU only, offscreen GL where a library for it exists."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
from aibojax.gl import choose_offscreen_gl  # noqa: E402

choose_offscreen_gl()
