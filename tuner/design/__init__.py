"""Design: the gains, tuned by optimisation on the model.

Takes a spec and the model. Gives a :class:`~tuner.design.result.TuneResult`
(:mod:`~tuner.design.result`, the result types, low in the stage): the stage order in
one pipeline (:mod:`~tuner.design.pipeline`): a convex first design
(:mod:`~tuner.design.initial`), the starts (:mod:`~tuner.design.starts`) of the NLP
(:mod:`~tuner.design.problem`) solved by IPOPT
(:mod:`~tuner.design.solve`), the schedule (:mod:`~tuner.design.schedule`), the
robustness box (:mod:`~tuner.design.robust`), the stability screen
(:mod:`~tuner.design.stability`) and the sensitivities (:mod:`~tuner.design.sensitivity`, of
what :mod:`~tuner.design.differences` defines);
and what the design puts in the results directory (:mod:`~tuner.design.gains_files`: the
record of gains.yaml, which :mod:`tuner.results.gains` writes; :mod:`~tuner.design.sensitivity_files`:
``tuner analyze --elasticity`` and the sensitivity tables' method).

May import: core, spec, results, runtime, model.
"""
