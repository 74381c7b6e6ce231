"""tuner: optimisation-based tuning of a tram's feed-forward cascade PI steering controller."""

__version__ = "0.1.0"
__all__ = ["__version__"]
