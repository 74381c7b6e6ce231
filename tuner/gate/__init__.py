"""Gate: the independent check (``tuner check``), a second implementation of the loop.

Takes a spec and a results directory. Gives the verdict of a model that shares no code
with :mod:`tuner.model` and no CasADi: the check's own plant and controller, simulated
by fixed-step Runge-Kutta (:mod:`~tuner.gate.simulate`) on its own track geometry
(:mod:`~tuner.gate.track`), at the speeds and with the scheduled gains of
:mod:`~tuner.gate.schedule`, its linear figures with
python-control (:mod:`~tuner.gate.linear`), every model and grid point
(:mod:`~tuner.gate.gate`), the robustness certificate (:mod:`~tuner.gate.certify`),
what is wrong with the directory itself (:mod:`~tuner.gate.findings`), the rendering
(:mod:`~tuner.gate.render`), and a route's curves (:mod:`~tuner.gate.route`, rendered by
:mod:`~tuner.gate.route_render`, written as :mod:`tuner.results.route_file` holds it).

May import: core, spec, results, runtime; never model or design (tests/project/test_layers.py).
"""
