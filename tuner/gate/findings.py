"""What ``tuner check`` finds wrong with a results directory besides the loop's figures.

Each function returns one line per finding; any finding fails the check. The gate
adds a function here for each thing in DIR it verifies:

* :func:`bounds_findings`: a gain (of ``gains:`` or of a schedule row) outside the
  spec's ``bounds``.
* :func:`trust_findings`: the rules of :mod:`tuner.spec.trust` applied to the gains
  read and this check's own nominal figures: a gain on a bound the spec does not
  allow, an infinite bandwidth, a smallest margin below ``specs.min_margin_pct``
  (less the measured agreement on that spec).
* :func:`claims_findings`: a figure that ``DIR/figures.json`` reports at a grid point,
  with the gains that point runs (stored per point), and that the independent nominal
  model does not reproduce within 1%
  (docs/model.md, the sampled-data discretisation). A spec can hold under both models while the design model is
  wrong (a feed-forward filter discretised by the wrong rule moves the lateral peak
  well inside the allowance); this finds it.
* :func:`speed_change_findings`: a speed change's figure that ``DIR/figures.json``
  reports (its run's and the constant-speed runs' lateral, stroke and stroke-rate
  peaks) and that the gate's own run of it (:mod:`tuner.gate.speed_change`) does not
  reproduce within the same 1%, or that was read from other gains or by another rule.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tuner.core.numbers import read_number
from tuner.results.figures_file import SPEED_CHANGE_GAINS_RULE, load_figures_json
from tuner.results.gains import GainsRecord, same_as_written
from tuner.spec.schema import Spec
from tuner.spec.speed_changes import SpeedChangeFigures
from tuner.spec.trust import infinite_bandwidths, thinnest_margin, trust_reasons
from tuner.spec.verdicts import PointFigures, spec_margins

if TYPE_CHECKING:
    from tuner.gate.points import ModelResult

__all__ = [
    "CLAIMED_FIGURES",
    "CLAIM_TOLERANCE",
    "Agreement",
    "bounds_findings",
    "trust_findings",
    "claims_findings",
    "speed_change_findings",
    "measured_agreement",
]

# relative: a gain is exp of a log-gain clipped to the bound's log, an ulp or so off it
# (and a gains.yaml of the older format kept 10 significant digits)
_BOUND_ROUNDING = 1e-9
CLAIMED_FIGURES = ("lateral_peak_mm", "stroke_peak_mm", "max_sensitivity", "noise_gain")
"""The figures of figures.json compared with the nominal model's."""
SPEED_CHANGE_FIGURES = ("lateral_peak_mm", "stroke_peak_mm", "stroke_rate_peak_mm_s")
"""The figures of each speed change's runs in figures.json compared with the gate's: the
three peaks of the run and of the constant-speed runs at its entry and exit speeds."""
CLAIM_TOLERANCE = 0.01
"""Relative: the reported figures agree with a fine-step simulation within 1%
(docs/model.md, the sampled-data discretisation)."""
_FLOOR = 1e-6  # absolute, in each figure's unit: below this two values are both zero


@dataclass(frozen=True)
class Agreement:
    """How far the design's and the gate's margins lie apart (dimensionless, per spec;
    ``stable``'s in spectral radius), measured at ``points`` points of figures.json.
    The certificate tolerates no more than this (:mod:`tuner.gate.certify`)."""

    margins: dict[str, float]
    points: int

    def tolerance(self, name: str) -> float:
        """How far below zero spec ``name``'s margin may fall: its measured difference, else 0."""
        return self.margins.get(name, 0.0)

    def as_dict(self) -> dict[str, object]:
        return {"points": self.points, "margins": dict(sorted(self.margins.items()))}


def bounds_findings(spec: Spec, record: GainsRecord) -> list[str]:
    """One line per gain, of ``gains:`` or of a schedule row, outside the spec's ``bounds``.

    The box is :meth:`Spec.gain_bounds` (the defaults when the spec gives none), widened
    by ``1e-9`` (relative) for a log-gain's rounding and older files' 10 significant digits.
    """
    rows = [("gains", dict(record.gains))]
    rows += [(f"schedule[{index}]", row) for index, row in enumerate(record.schedule)]
    findings = []
    for where, row in rows:
        for key, (low, high) in spec.gain_bounds().items():
            value = row[key]
            if not low * (1 - _BOUND_ROUNDING) <= value <= high * (1 + _BOUND_ROUNDING):
                findings.append(f"{where}.{key} = {value:.10g} is outside the spec's bounds [{low:g}, {high:g}]")
    return findings


def trust_findings(spec: Spec, record: GainsRecord, nominal: ModelResult, agreement: Agreement) -> list[str]:
    """The verdict rules of :mod:`tuner.spec.trust` on the gains of ``record`` (every
    schedule row, or the one gain set) and the independent nominal model's figures at
    every speed and curve it checked; the margin may fall short of
    ``specs.min_margin_pct`` by the two implementations' measured agreement on that
    spec (:func:`measured_agreement`), no more."""
    rows = list(record.schedule) if record.schedule else [dict(record.gains)]
    labelled = [
        (f"{p.figures.speed_kmh:.4g} km/h on R = {p.figures.radius_m:g} m, nominal model", p.figures, None)
        for p in nominal.points
    ]
    thinnest = thinnest_margin(spec, labelled, agreement.tolerance)
    tolerance = 0.0 if thinnest is None else agreement.tolerance(thinnest.spec)
    infinite = infinite_bandwidths((f"{p.figures.speed_kmh:.4g} km/h", p.figures) for p in nominal.points)
    reasons = trust_reasons(spec, rows, thinnest, infinite, tolerance)
    return [f"not met although every limit holds: {reason}" for reason in reasons]


def _same_gains(claimed: object, used: dict[str, float]) -> bool:
    if not isinstance(claimed, dict) or set(claimed) != set(used):
        return False
    for key, value in used.items():
        number = read_number(claimed[key])
        if number is None or not same_as_written(number, value):  # as gains.yaml wrote it
            return False
    return True


def _disagree(claimed: float, found: float) -> bool:
    if math.isinf(claimed) or math.isinf(found):
        return claimed != found
    return abs(claimed - found) > CLAIM_TOLERANCE * max(abs(claimed), abs(found)) + _FLOOR


def _claimed_gains(claim: dict, document: dict, record: GainsRecord) -> object:
    """The gains a point of figures.json was computed with: its own ``gains`` (what
    ``tuner tune`` writes), else the document's one ``gains`` for fixed gains (a file
    without per-point gains); None for a
    schedule's point without them (the document's ``gains`` is one breakpoint's)."""
    if "gains" in claim:
        return claim["gains"]
    return None if record.schedule else document.get("gains")


def claims_findings(figures_path: Path, nominal: ModelResult, record: GainsRecord) -> list[str]:
    """One line per figure of ``figures_path`` that the nominal model contradicts.

    Every point of figures.json is compared, with the gains it records (``gains`` of
    the point; of the document for fixed gains), at the nominal model's point of the
    same speed and radius: those gains must be the ones ``record`` runs there, and each
    of :data:`CLAIMED_FIGURES` must agree within :data:`CLAIM_TOLERANCE`. A point the
    nominal model did not run, and a schedule's figures.json without gains per point
    (written before they were stored: one line for the file), are findings too. A
    directory without figures.json has none; one that is not the document ``tuner
    tune`` writes is itself a finding.
    """
    if not figures_path.exists():
        return []
    try:
        document: Any = load_figures_json(figures_path)
        claims = [(float(p["speed_kmh"]), float(p["radius_m"]), p) for p in document["points"]]
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return [f"{figures_path}: not the figures document tuner tune writes"]
    checked = {(point.figures.speed_kmh, point.figures.radius_m): point for point in nominal.points}
    findings, unknown = [], 0
    for speed, radius, claim in claims:
        where = f"{speed:g} km/h on R = {radius:g} m"
        point, gains = checked.get((speed, radius)), _claimed_gains(claim, document, record)
        if gains is None:
            unknown += 1
        elif point is None:
            findings.append(f"{figures_path}: the point at {where} is not one the check runs (the spec's grid)")
        elif not _same_gains(gains, point.gains):
            runs = _record_name(record)
            findings.append(f"{figures_path}: the figures at {where} are of gains other than those {runs} runs there")
        else:
            findings += _figure_findings(figures_path, where, claim, point.figures)
    if unknown:
        findings.append(
            f"{figures_path}: records no gains per point ({unknown} of {len(claims)} points), so its figures "
            "cannot be compared with the gains the schedule runs at each; re-run tuner tune"
        )
    return findings


def _record_name(record: GainsRecord) -> str:
    """How a finding names the gains record: its schedule or its one gain set."""
    return "the schedule of gains.yaml" if record.schedule else "gains.yaml"


def _compared(figures_path: Path, label: str, claimed: float | None, found: float, finder: str) -> list[str]:
    """The finding (none, or one) of a figure figures.json claims against the gate's."""
    if claimed is None:
        return [f"{figures_path}: {label}: missing"]
    if not _disagree(claimed, found):
        return []
    change = 100 * (claimed - found) / found if found else math.inf
    return [
        f"{figures_path}: {label} is {claimed:.6g}, {finder} finds {found:.6g} ({change:+.3g}%); "
        "the design model disagrees with the loop the spec describes"
    ]


def _figure_findings(figures_path: Path, where: str, claim: dict, figures: PointFigures) -> list[str]:
    findings = []
    for key in CLAIMED_FIGURES:
        claimed, found = read_number(claim.get(key)), float(getattr(figures, key))
        findings += _compared(figures_path, f"{key} at {where}", claimed, found, "the independent nominal model")
    return findings


def _speed_change_key(entry: Mapping[str, object]) -> tuple[int, float, float]:
    """``(curve, entry_speed_kmh, exit_speed_kmh)`` of a speed change (figures.json's or the gate's)."""
    return (int(entry["curve"]), float(entry["entry_speed_kmh"]), float(entry["exit_speed_kmh"]))  # type: ignore[call-overload, arg-type]


def _same_rows(claimed: object, rows: Sequence[Mapping[str, float]]) -> bool:
    """figures.json's ``schedule`` of a speed change is the rows ``rows`` (as gains.yaml wrote them)."""
    if not isinstance(claimed, list) or len(claimed) != len(rows):
        return False
    return all(_same_gains(row, dict(used)) for row, used in zip(claimed, rows, strict=True))


def speed_change_findings(figures_path: Path, gate: Sequence[SpeedChangeFigures], record: GainsRecord) -> list[str]:
    """One line per speed change of ``figures_path`` that the gate's run contradicts.

    Each entry of figures.json's ``speed_changes`` is matched to the gate's run of the
    same curve, entry and exit speed (``gate``, every entry of ``track.speed_changes``);
    its gains must have been read by :data:`~tuner.results.figures_file.SPEED_CHANGE_GAINS_RULE`
    from the rows ``record`` runs (its schedule, or its one gain set as one row), and
    each of :data:`SPEED_CHANGE_FIGURES` of the run and of the constant-speed runs at its
    entry and exit speeds must agree within :data:`CLAIM_TOLERANCE`. A speed change of
    the spec that figures.json does not hold, one it holds that the spec does not list,
    and a figures.json without ``speed_changes`` for a spec with some (written before
    they were recorded) are findings too. No figures.json, or one that is not the
    document (a finding of :func:`claims_findings`): none here.
    """
    if not figures_path.exists():
        return []
    try:
        document: Any = load_figures_json(figures_path)
    except (OSError, ValueError):
        return []  # claims_findings names the file
    recorded = document.get("speed_changes") if isinstance(document, dict) else None
    if recorded is None:
        if not gate:
            return []
        return [f"{figures_path}: records no speed changes (the spec lists {len(gate)}); re-run tuner tune"]
    try:
        claims = {_speed_change_key(entry): entry for entry in recorded}
    except (ValueError, TypeError, KeyError):
        return [f"{figures_path}: speed_changes: not the list of speed changes tuner tune writes"]
    rows = list(record.schedule) or [{"speed_kmh": 0.0, **record.gains}]
    findings = []
    for row in gate:
        key = _speed_change_key(row.as_dict())
        where = f"the speed change {row.change.describe()} on R = {row.radius_m:g} m"
        claim = claims.pop(key, None)
        if claim is None:
            findings.append(f"{figures_path}: {where} of the spec is not recorded; re-run tuner tune")
        elif claim.get("gains_rule") != SPEED_CHANGE_GAINS_RULE or not _same_rows(claim.get("schedule"), rows):
            runs = _record_name(record)
            findings.append(f"{figures_path}: the figures of {where} are not of the gains {runs} runs there")
        else:
            findings += _speed_change_figure_findings(figures_path, where, claim, row)
    for curve, entry, exit_ in claims:
        findings.append(
            f"{figures_path}: the speed change {entry:g} -> {exit_:g} km/h on curve {curve} is not one of the spec's"
        )
    return findings


def _speed_change_figure_findings(
    figures_path: Path, where: str, claim: Mapping[str, object], gate: SpeedChangeFigures
) -> list[str]:
    found = gate.as_dict()
    sides: tuple[tuple[str, object, Any], ...] = (
        ("", claim, found),
        ("entry_constant.", claim.get("entry_constant"), found["entry_constant"]),
        ("exit_constant.", claim.get("exit_constant"), found["exit_constant"]),
    )
    findings = []
    for prefix, claimed_side, found_side in sides:
        for key in SPEED_CHANGE_FIGURES:
            claimed = read_number(claimed_side.get(key)) if isinstance(claimed_side, dict) else None
            label = f"{prefix}{key} of {where}"
            findings += _compared(figures_path, label, claimed, float(found_side[key]), "the gate's run")
    return findings


class _Claimed:
    """A point of figures.json read as figures: each attribute its number, NaN where
    the point has none (a spec whose figure is missing then has no finite margin)."""

    def __init__(self, claim: Mapping[str, object]):
        self._claim = claim

    def __getattr__(self, name: str) -> float:
        value = read_number(self._claim.get(name))
        return math.nan if value is None else value


def _margins_of(spec: Spec, figures: PointFigures | _Claimed) -> dict[str, float]:
    """The spec's margins (:func:`tuner.spec.verdicts.spec_margins`), and ``stable``'s as
    ``1 - spectral radius``."""
    margins = spec_margins(spec, figures)  # type: ignore[arg-type]  # _Claimed reads as PointFigures
    margins["stable"] = 1 - figures.spectral_radius
    return margins


def measured_agreement(figures_path: Path, nominal: ModelResult, record: GainsRecord, spec: Spec) -> Agreement:
    """How far the design's figures (``figures_path``) and the independent nominal
    model's lie apart, in margin: per spec, the largest difference of its margin over
    every point of figures.json whose gains are the ones the nominal model ran there.
    No such point (no figures.json, or none comparable): zero, nothing tolerated."""
    if not figures_path.exists():
        return Agreement({}, 0)
    try:
        document: Any = load_figures_json(figures_path)
        claims = [(float(p["speed_kmh"]), float(p["radius_m"]), p) for p in document["points"]]
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return Agreement({}, 0)
    checked = {(point.figures.speed_kmh, point.figures.radius_m): point for point in nominal.points}
    apart: dict[str, float] = {}
    compared = 0
    for speed, radius, claim in claims:
        point, gains = checked.get((speed, radius)), _claimed_gains(claim, document, record)
        if point is None or gains is None or not _same_gains(gains, point.gains):
            continue
        design, independent = _margins_of(spec, _Claimed(claim)), _margins_of(spec, point.figures)
        compared += 1
        for name in sorted(design.keys() & independent.keys()):  # a set's order varies run to run
            if math.isfinite(design[name]) and math.isfinite(independent[name]):
                apart[name] = max(apart.get(name, 0.0), abs(design[name] - independent[name]))
    return Agreement(apart, compared)
