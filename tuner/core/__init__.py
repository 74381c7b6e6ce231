"""Core: what every stage stands on, and nothing of any stage.

Takes nothing from the rest of the package. Gives the error hierarchy
(:mod:`~tuner.core.errors`, every user-facing fault a :class:`~tuner.core.errors.TunerError`),
bounded reading of a user's file (:mod:`~tuner.core.reader`: size, encoding, plain YAML,
quoting of what is echoed back), atomic writing and staging of a results directory
(:mod:`~tuner.core.atomic`), the console helpers of every command's output
(:mod:`~tuner.core.console`), the one codec of the numbers in a results file
(:mod:`~tuner.core.numbers`) and unit conversions (:mod:`~tuner.core.units`).

May import: nothing of tuner but the top package's version.
"""
