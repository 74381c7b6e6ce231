"""Spec: the user's spec file, parsed once into frozen, validated objects.

Takes a spec file (and, for ``tuner route``, its route file). Gives the typed
:class:`~tuner.spec.schema.Spec` (:mod:`~tuner.spec.schema`), its validation messages and
plausible ranges (:mod:`~tuner.spec.validation`), the work budget that bounds a run
(:mod:`~tuner.spec.budget`), the limits that apply (:mod:`~tuner.spec.limits`), the route
of a whole line (:mod:`~tuner.spec.route`), the generated spec reference
(:mod:`~tuner.spec.reference`), the one table of figures (:mod:`~tuner.spec.figures`:
each figure's key, label, unit, limit and gating spec) and the spec's rules read from
it: which figure holds which spec, by what margin (:mod:`~tuner.spec.verdicts`; pure
Python, so the design and the independent check share the rules and nothing else). The contract: docs/spec.md.

May import: core.
"""
