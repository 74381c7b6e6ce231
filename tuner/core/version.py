"""The version of tuner, in one place (``tuner.__version__`` re-exports it)."""

__version__ = "0.1.0"
__all__ = ["__version__"]
