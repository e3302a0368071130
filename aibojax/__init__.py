"""aibojax: batched JAX/MJX simulation and learning for four-legged robot soccer."""

__version__ = "0.1.0"
