"""Results: what a results directory holds, read back and rendered from its files.

Takes the files a tune wrote (``gains.yaml`` above all). Gives each file its one owner,
its writer beside its reader over one schema: ``gains.yaml`` with its provenance and the
one staleness check (:mod:`~tuner.results.gains`), ``check.json``
(:mod:`~tuner.results.check_file`), ``figures.json`` (:mod:`~tuner.results.figures_file`),
``route.csv`` (:mod:`~tuner.results.route_file`) and the sensitivity tables
(:mod:`~tuner.results.sensitivity_file`); the one
schedule interpolation, the controller's own law (:mod:`~tuner.results.interpolation`),
the exports rendered from ``gains.yaml`` alone (:mod:`~tuner.results.export`, with the
schedule files of :mod:`~tuner.results.schedule_files` and the controller's C and ST
code of :mod:`~tuner.results.controller_code`), the exported controller's form and its
Python reference (:mod:`~tuner.results.controller_reference`, whose blocks the design
model runs too), and the console tables of an evaluation (:mod:`~tuner.results.tables`).
The directory's contents: docs/results.md.

It sits low in the imports although it comes after the design in the data's flow:
the design writes these files and the check and the report read them, so all three
share this format without importing each other.

May import: core, spec.
"""
