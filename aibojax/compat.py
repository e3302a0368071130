"""Compatibility with newer JAX for brax 0.14.2's trainers.

brax 0.14.2's PPO/SAC call ``jax.device_put_replicated``, which JAX >= 0.10 no longer
exports at the top level (the GPU image here has jax 0.11.2). The function still lives
in ``jax._src.api``; ``restore_device_put_replicated`` puts it back. Call it only before
running a brax trainer; on JAX versions that still export it, it does nothing.
"""

from __future__ import annotations

import jax


def restore_device_put_replicated() -> bool:
    """Re-export ``jax.device_put_replicated`` if missing; True when it was restored."""
    if hasattr(jax, "device_put_replicated"):
        return False
    from jax._src.api import device_put_replicated

    jax.device_put_replicated = device_put_replicated
    return True
