"""The one table of figures: each figure's key, label, unit, the spec field of its limit
and the name of the spec that gates it.

Everything that names a figure is derived from :data:`FIGURES`: the figures of a point
(:data:`tuner.spec.verdicts.FIGURE_KEYS`), the verdict rules and margins
(:func:`tuner.spec.verdicts.spec_checks`, :func:`~tuner.spec.verdicts.spec_limit`,
:func:`~tuner.spec.verdicts.spec_margins`), the console tables of ``tuner analyze`` /
``tuner tune`` (:mod:`tuner.results.tables`) and of ``tuner check``
(:mod:`tuner.gate.render`), and the margin columns of ``route.csv``
(:mod:`tuner.results.route_file`). A new figure, or a figure's new limit, is one row
here. Docs: docs/figures.md.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = [
    "Figure",
    "FIGURES",
    "STABLE",
    "LATERAL_TARGET",
    "GATED_SPECS",
    "GATING",
    "FIGURE_OF",
    "SHORT_NAMES",
    "SPEED_ONLY",
    "FORMER_NAMES",
    "current_name",
    "current_names",
    "figure_of_spec",
]


@dataclass(frozen=True)
class Figure:
    """One figure of a grid point.

    Attributes
    ----------
    key : str
        Its name in :class:`~tuner.spec.verdicts.PointFigures`, figures.json,
        check.json and sensitivity.csv.
    label : str
        Its column header in the console tables.
    unit : str
        Its unit (``""``: dimensionless).
    limit : str, optional
        The spec field of its limit (``specs.<name>`` or ``actuator.<name>``); None for a
        figure that is reported, never judged.
    gated : str, optional
        The name of the spec that judges it (the key of a point's checks and margins,
        of ``robustness.gated_specs``); None with ``limit``.
    short : str
        How the 80-column tables name that spec where it fails: the column's words.
    narrow : bool
        Shown in the 80-column tables (``--wide`` shows every figure).
    lower : bool
        The limit is a least value (the figure must be at least the limit).
    column : bool
        Shown in the console tables at all.
    checked : bool
        The independent check computes it too (``tuner check`` tables it).
    run : bool
        A figure of the run through the curve (a peak of its time response); the others
        are of the speed and the plant alone, the same on every curve.
    """

    key: str
    label: str
    unit: str
    limit: str | None = None
    gated: str | None = None
    short: str = ""
    narrow: bool = False
    lower: bool = False
    column: bool = True
    checked: bool = True
    run: bool = False


FIGURES: tuple[Figure, ...] = (
    Figure(
        "lateral_peak_mm", "lateral mm", "mm", "specs.lateral_peak_mm", "lateral_peak", "lateral", narrow=True, run=True
    ),
    Figure("overshoot_pct", "overshoot %", "%", "specs.overshoot_pct", "overshoot", "overshoot"),
    Figure("inner_bandwidth_rad_s", "inner rad/s", "rad/s"),
    Figure("outer_first_crossing_rad_s", "outer 1st", "rad/s"),
    Figure("outer_last_crossing_rad_s", "outer last", "rad/s"),
    # the crossing specs.bandwidth_definition names, which the ratio divides by
    Figure("outer_bandwidth_rad_s", "outer rad/s", "rad/s", column=False),
    Figure("bandwidth_ratio", "ratio", "", "specs.bandwidth_ratio", "bandwidth_ratio", "ratio"),
    Figure("max_sensitivity", "Ms", "", "specs.max_sensitivity", "max_sensitivity", "Ms", narrow=True),
    Figure(
        "max_complementary_sensitivity",
        "Mt",
        "",
        "specs.max_complementary_sensitivity",
        "max_complementary_sensitivity",
        "Mt",
    ),
    Figure("noise_gain", "noise", "", "specs.max_noise_gain", "noise_gain", "noise"),
    Figure("steady_state_error_mm", "e_ss mm", "mm", checked=False, run=True),  # no spec gates it
    Figure("stroke_peak_mm", "stroke mm", "mm", "actuator.stroke_limit_mm", "stroke", "stroke", narrow=True, run=True),
    Figure(
        "stroke_rate_peak_mm_s",
        "rate mm/s",
        "mm/s",
        "actuator.stroke_rate_limit_mm_s",
        "stroke_rate",
        "rate",
        narrow=True,
        run=True,
    ),
    Figure("slowest_decay_s", "decay s", "s", "specs.slowest_decay_s", "slowest_decay", "decay"),
    Figure("outer_max_sensitivity", "Ms outer", "", "specs.max_outer_sensitivity", "outer_sensitivity", "Ms outer"),
    Figure("inner_max_sensitivity", "Ms inner", "", "specs.max_inner_sensitivity", "inner_sensitivity", "Ms inner"),
    Figure(
        "delay_margin_s", "delay margin s", "s", "specs.min_delay_margin_s", "delay_margin", "delay margin", lower=True
    ),
)
"""Every figure of a grid point, in the order of the tables and of figures.json."""

STABLE = "stable"
"""The spec every point is held to besides its figures' limits: the closed loop's
spectral radius below 1 (the point's ``spectral_radius``, no limit field)."""

LATERAL_TARGET = "lateral_target"
"""The design target below the lateral allowance (``specs.lateral_target_mm``):
reported at every point, never gating."""

GATED_SPECS: tuple[str, ...] = (STABLE, *(figure.gated for figure in FIGURES if figure.gated is not None))
"""Every spec that gates a point: ``stable``, then each figure's, in the table's order."""

GATING: dict[str, Figure] = {figure.gated: figure for figure in FIGURES if figure.gated is not None}
"""The figure of each gating spec, by spec name."""

FIGURE_OF: dict[str, str] = {name: figure.key for name, figure in GATING.items()}
"""The figure each gating spec judges, by spec name (``lateral_peak``: ``lateral_peak_mm``)."""

SPEED_ONLY: frozenset[str] = frozenset({STABLE} | {name for name, figure in GATING.items() if not figure.run})
"""The gating specs of the speed and the plant alone, the same on every curve."""

SHORT_NAMES: dict[str, str] = {STABLE: "unstable"} | {
    figure.gated: figure.short for figure in FIGURES if figure.gated is not None and figure.short != figure.gated
}
"""Spec names as the 80-column tables print them: the column headers' words."""


FORMER_NAMES: dict[str, str] = {
    "peak_complementary_sensitivity": "max_complementary_sensitivity",  # the figure's key
    "complementary_sensitivity": "max_complementary_sensitivity",  # the spec's name in checks and gated_specs
}
"""Names an older figures.json, gains.yaml or spec gives a figure or a spec, by the name
it has now (one name per figure: the spec's). Every reader takes either
(:func:`current_name`, :func:`current_names`)."""


def current_name(name: str) -> str:
    """``name`` as the table names it now (a former name of :data:`FORMER_NAMES` replaced)."""
    return FORMER_NAMES.get(name, name)


def current_names(entry: dict) -> dict:
    """A point's mapping of figure (or spec) names with each former name replaced by its
    current one, the nested ``pass`` mapping of checks included; a name already present
    in its current form wins."""
    renamed = {key: value for key, value in entry.items() if key not in FORMER_NAMES}
    for key, value in entry.items():
        if key in FORMER_NAMES:
            renamed.setdefault(FORMER_NAMES[key], value)
    if isinstance(renamed.get("pass"), dict):
        renamed["pass"] = current_names(renamed["pass"])
    return renamed


def figure_of_spec(name: str) -> str:
    """The figure spec ``name`` judges (``stable``: ``spectral_radius``)."""
    return "spectral_radius" if name == STABLE else FIGURE_OF[name]
