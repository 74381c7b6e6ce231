"""Report: the tuning report, one self-contained HTML page.

Takes a results directory and its spec. Gives ``DIR/report/``: the directory's files
read and cross-checked (:mod:`~tuner.report.inputs`), every number drawn computed from
them with the model (:mod:`~tuner.report.plotdata`; the margins of the loop at the plant
input, :mod:`~tuner.report.margins`), the figures drawn with matplotlib
(:mod:`~tuner.report.plots`), the tables (:mod:`~tuner.report.sections`; the record
``tuner check`` stored, :mod:`~tuner.report.check_record`), the page assembled
(:mod:`~tuner.report.page`) and written as HTML (:mod:`~tuner.report.html`).

May import: core, spec, results, runtime, model; never design or check.
"""
