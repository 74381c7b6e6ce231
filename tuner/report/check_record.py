"""The page's section on ``tuner check``: the record it stored in ``DIR/check.json``.

The check is the independent gate (:mod:`tuner.gate`, which the report may not
import): the page shows what it concluded, as it stored it, per model its verdict line
and the robustness box's certificate (the worst point of each gated spec), tied to the
gains on the page by their sha256 (:func:`tuner.report.inputs.read_report_inputs`).
"""

from __future__ import annotations

import math

from tuner.report.html import PageSection
from tuner.report.inputs import CHECK_RECORD, ReportInputs

__all__ = ["check_section"]


def _percent(value: object) -> str:
    if value == "-inf":
        return "-inf"
    return f"{100 * value:+.3g}%" if isinstance(value, (int, float)) and math.isfinite(value) else "-"


def _scale(value: object) -> str:
    return f"x{value:.4g}" if isinstance(value, (int, float)) else "-"


def _models_table(document: dict) -> tuple[str, tuple[str, ...], tuple[tuple[object, ...], ...]]:
    rows = []
    for model in document.get("models", []):
        if not isinstance(model, dict):
            continue
        passed = model.get("pass") is True
        rows.append(
            (
                (str(model.get("label", "-")), "text"),
                (str(model.get("description", "-")), "text"),
                str(model.get("points", "-")),
                (str(model.get("failing_points", "-")), "" if passed else "fail"),
                (str(model.get("verdict", "-")), "text" if passed else "text fail"),
            )
        )
    header = ("model", "plant", "points", "failing", "verdict")
    return ("the check's models: each judges every speed x curve it checks", header, tuple(rows))


def _lag_ms(value: object) -> str:
    """The measured beta's lag (s) in ms; "-" where the record has none."""
    return f"{1e3 * value:.4g}" if isinstance(value, (int, float)) and not isinstance(value, bool) else "-"


def _certificate_table(robustness: dict) -> tuple[str, tuple[str, ...], tuple[tuple[object, ...], ...]]:
    tolerances = (
        robustness.get("agreement", {}).get("margins", {}) if isinstance(robustness.get("agreement"), dict) else {}
    )
    rows = []
    for point in robustness.get("worst", []):
        if not isinstance(point, dict):
            continue
        margin = point.get("margin")
        failing = margin == "-inf" or (isinstance(margin, (int, float)) and margin < 0)
        radius = point.get("radius_m")
        name = str(point.get("spec", "-"))
        tolerated = "none" if name == "stable" else _percent(tolerances.get(name, 0.0)).lstrip("+")
        rows.append(
            (
                (name, "text"),
                (_percent(margin), "fail" if failing else ""),
                f"{point['speed_kmh']:.4g}" if isinstance(point.get("speed_kmh"), (int, float)) else "-",
                f"{radius:g}" if isinstance(radius, (int, float)) else "every curve",
                _scale(point.get("tau_scale")),
                _scale(point.get("speed_scale")),
                _scale(point.get("lever_scale")),
                _scale(point.get("sensor_offset_scale")),
                _scale(point.get("beta_scale")),
                _lag_ms(point.get("beta_delay_s")),
                (str(point.get("found_by", "-")), "text"),
                tolerated,
            )
        )
    header = (
        "gated spec",
        "margin",
        "V km/h",
        "R m",
        "tau",
        "speed",
        "lever",
        "sensor offset",
        "beta",
        "beta lag ms",
        "found by",
        "tolerated",
    )
    caption = (
        f"robustness box certificate: {robustness.get('samples', '-')} seeded samples and "
        f"{robustness.get('search_evaluations', '-')} search evaluations; the worst point of each gated spec"
    )
    return (caption, header, tuple(rows))


def check_section(inputs: ReportInputs, command: str) -> PageSection:
    """What ``tuner check`` stored for these gains, or how to get it."""
    document = inputs.check
    if document is None:
        note = inputs.check_note or f"No {CHECK_RECORD} in the results directory: tuner check has not been run on it."
        return PageSection("Independent check", notes=(f"{note} Run {command} (it stores {CHECK_RECORD}).",))
    passed = document.get("pass") is True
    paragraphs = [
        str(document.get("header", "")),
        "check passed: every spec holds in every model and the box certificate holds"
        if passed
        else "check FAILED: see the failing models, the findings and the certificate below",
    ]
    findings = [str(finding) for finding in document.get("findings", []) or []]
    notes = tuple(f"finding: {finding}" for finding in findings)
    tables = [_models_table(document)]
    robustness = document.get("robustness")
    if isinstance(robustness, dict):
        tables.append(_certificate_table(robustness))
        paragraphs += [str(line).strip() for line in document.get("robustness_summary", [])[-2:]]
    else:
        paragraphs.append("The spec has no robustness samples: the check stored no box certificate.")
    return PageSection("Independent check (tuner check)", tuple(paragraphs), tables=tuple(tables), notes=notes)
