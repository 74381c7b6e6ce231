"""One small writer per output format, and the atomic staging of a results directory."""

from tuner.writers.atomic import stage_directory, write_atomic

__all__ = ["stage_directory", "write_atomic"]
