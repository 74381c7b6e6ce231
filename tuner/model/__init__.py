"""Model: the one symbolic model of the loop, and its figures.

Takes a spec (its controller, plant and track). Gives the discrete closed loop as
CasADi functions (:mod:`~tuner.model.loop`), the disturbance ``beta(t)`` of the track
geometry (:mod:`~tuner.model.track`), the compiled simulation blocks
(:mod:`~tuner.model.kernels`) and the runs, frequency responses and decay rates sampled
from them with their exact derivatives (:mod:`~tuner.model.samples`), the operating points a design is held at
(:mod:`~tuner.model.scenarios`), the evaluator of every figure at every speed x curve
(:mod:`~tuner.model.evaluate`) and the two maxima the sensitivities differentiate, with
their derivatives (:mod:`~tuner.model.peaks`). The loop, the disturbance and the discretisation:
docs/model.md; the figures: docs/figures.md.

May import: core, spec, results (the schedule interpolation).
"""
