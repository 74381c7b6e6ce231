"""The text sections of the report page: provenance, the margins of the loop, and the
full table of figures."""

from __future__ import annotations

import ctypes
import math
import platform
from collections.abc import Mapping
from importlib import metadata as packages
from pathlib import Path

from tuner.core.console import format_figure
from tuner.core.version import __version__
from tuner.report.html import PageSection
from tuner.report.inputs import ReportInputs
from tuner.report.margins import LoopMargins
from tuner.report.plotdata import GridCell, speed_label
from tuner.results.tables import FIGURE_SPECS, shown_figure
from tuner.spec.figures import FIGURES, LATERAL_TARGET
from tuner.spec.schema import Spec, spec_sha256
from tuner.spec.verdicts import FIGURE_KEYS, PointFigures

__all__ = ["provenance_section", "table_section", "box_search_table", "margins_table", "ipopt_version"]

_NEAR = 0.01  # a cell within 1% of its limit is shaded
_REPORT_SOFTWARE = (
    ("casadi", "casadi"),
    ("numpy", "numpy"),
    ("python-control", "control"),
    ("matplotlib", "matplotlib"),
)
_HEADERS = {  # the full table's column headers: the console tables' labels, each with its unit
    figure.key: figure.label
    if not figure.unit or figure.label.endswith(figure.unit)
    else f"{figure.label} {figure.unit}"
    for figure in FIGURES
}


def ipopt_version() -> str:
    """The version of the IPOPT that CasADi's ``ipopt`` plugin loads (its ``GetIpoptVersion``)."""
    import casadi

    try:
        library = ctypes.CDLL(str(Path(casadi.__file__).parent / "libipopt.so"))
        parts = [ctypes.c_int() for _ in range(3)]
        library.GetIpoptVersion(*(ctypes.byref(part) for part in parts))
    except (OSError, AttributeError) as error:
        return f"unknown ({error})"
    return ".".join(str(part.value) for part in parts)


def _software_rows(recorded: object) -> list[tuple[str, str]]:
    """The versions the tune recorded (``gains.yaml`` ``software:``) and those of this report."""
    tune = ", ".join(f"{name} {version}" for name, version in recorded.items()) if isinstance(recorded, dict) else "-"
    report = [f"python {platform.python_version()}"]
    for shown, name in _REPORT_SOFTWARE:
        try:
            report.append(f"{shown} {packages.version(name)}")
        except packages.PackageNotFoundError:
            report.append(f"{shown} not installed")
    report.insert(2, f"IPOPT {ipopt_version()} (CasADi's plugin)")
    return [("software of the tune (gains.yaml software:)", tune), ("software of this report", ", ".join(report))]


def _text(value: object) -> str:
    """A cell's text: a number as the tables print it, an absent value as '-'."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return format_figure(value)
    return str(value)


def provenance_section(spec: Spec, spec_path: Path, inputs: ReportInputs, command: str) -> PageSection:
    """Where the gains came from and how every figure on the page is redrawn."""
    metadata = inputs.record.metadata
    solver: dict = metadata.get("solver") if isinstance(metadata.get("solver"), dict) else {}  # type: ignore[assignment]
    rows = [
        ("spec", str(spec_path)),
        ("spec sha256 (recorded in gains.yaml)", inputs.record.spec_sha256 or "-"),
        ("spec sha256 (of the file now)", spec_sha256(spec_path)),
        ("tool version of the tune", _text(metadata.get("tool_version"))),
        ("tool version of this report", __version__),
        (
            "controller",
            f"{spec.controller.structure.value} {spec.controller.topology.value}, "
            f"Ts = {spec.controller.sample_time_s:g} s, {spec.controller.delay_samples} sample(s) delay, "
            f"{spec.controller.discretization.value}",
        ),
        ("solver", _text(solver.get("name"))),
        ("solver status", _text(solver.get("status"))),
        ("solver time (s)", _text(solver.get("time_s", inputs.run.get("solve_time_s")))),
        ("solver iterations", _text(solver.get("iterations"))),
        ("objective", f"{_text(solver.get('objective'))} = {_text(solver.get('objective_value'))}"),
        ("schedule", f"{len(inputs.record.schedule)} breakpoints" if inputs.record.schedule else "one gain set"),
        *_software_rows(metadata.get("software")),
    ]
    verdict = metadata.get("verdict")
    if isinstance(verdict, dict):  # {status, reasons}
        verdict, reasons = verdict.get("status", "-"), verdict.get("reasons") or []
    else:  # verdict: met | not_met, with verdict_reasons
        reasons = metadata.get("verdict_reasons") or []
    if verdict is not None:
        rows.append(("verdict of the tune", "; ".join([str(verdict), *map(str, reasons)])))
    paragraphs = (
        "Every number drawn comes from the figures code (tuner.model.evaluate, the CasADi design model) that tune "
        "verifies with; tuner check re-verifies the same gains on an independent simulation "
        "(its full tables: tuner check --verbose or --json).",
        f"Redraw the whole page: {command}. Each figure's own command is under it.",
    )
    table = ("provenance", ("item", "value"), tuple(((name, "text"), (value, "text")) for name, value in rows))
    return PageSection("Provenance", paragraphs, tables=(table,))


def _figure_cell(cell: GridCell, key: str) -> object:
    text = shown_figure(key, getattr(cell.figures, key))
    check = FIGURE_SPECS.get(key)
    if check is not None and cell.figures.checks.get(check) is False:
        return (f"{text} ✗", "fail")
    if key == "lateral_peak_mm" and cell.figures.checks.get(LATERAL_TARGET) is False:
        return (text, "near")
    return text


def table_section(cells: list[GridCell]) -> PageSection:
    """Every speed x curve: the gains' figures, the smallest margin and the verdict."""
    header = ("V km/h", "R m", *(_HEADERS.get(key, key) for key in FIGURE_KEYS), "smallest margin", "spec", "pass")
    rows = []
    for cell in cells:
        margin = f"{100 * cell.margin:+.3g}%" if math.isfinite(cell.margin) else "-inf"
        shade = "fail" if cell.margin < 0 else ("near" if cell.margin < _NEAR else "")
        rows.append(
            (
                format_figure(cell.figures.speed_kmh),
                format_figure(cell.figures.radius_m),
                *(_figure_cell(cell, key) for key in FIGURE_KEYS),
                (margin, shade),
                (cell.margin_spec, "text"),
                ("yes", "") if cell.figures.passed else ("no", "fail"),
            )
        )
    return PageSection(
        "Full table",
        (
            "Figures at every speed x curve of the report's grid with the gains the controller runs there; "
            "✗: spec not met; shaded yellow: within 1% of a limit (margin) or above the lateral target.",
        ),
        tables=(("figures at every grid point", header, tuple(rows)),),
    )


def box_search_table(record: object) -> tuple[str, tuple[str, ...], tuple[tuple[object, ...], ...]] | None:
    """The tune's search of the robustness box (``gains.yaml`` ``robustness: worst:``) as
    a page table: per gated spec the worst point found and its margin; None without one."""
    worst = record.get("worst") if isinstance(record, dict) else None
    if not isinstance(worst, list) or not worst:
        return None
    rows = []
    for point in worst:
        if not isinstance(point, dict):
            continue
        plant = point.get("plant")
        plant_text = ", ".join(f"{k} {_text(v)}" for k, v in plant.items()) if isinstance(plant, dict) else _text(plant)
        margin = point.get("margin")
        margin_text = f"{100 * margin:+.3g}%" if isinstance(margin, (int, float)) else _text(margin)
        shade = "fail" if (isinstance(margin, (int, float)) and margin < 0) or margin == "-inf" else ""
        rows.append(
            (
                (_text(point.get("spec")), "text"),
                _text(point.get("speed_kmh")),
                _text(point.get("radius_m")) if point.get("radius_m") is not None else "every curve",
                (plant_text, "text"),
                _text(point.get("value")),
                (margin_text, shade),
            )
        )
    header = ("spec", "V km/h", "R m", "plant", "value", "margin")
    return ("the tune's worst point of each gated spec over the robustness box", header, tuple(rows))


def _three_digits(value: float) -> str:
    return f"{value:.3g}" if math.isfinite(value) else "none"


def _checked_cell(figures: PointFigures | None, key: str, check: str) -> object:
    """A figure of the speed (the figures code's) for the margins table, shaded when its spec fails."""
    if figures is None:
        return "-"
    text = format_figure(getattr(figures, key))
    return (f"{text} ✗", "fail") if figures.checks.get(check) is False else text


def margins_table(
    margins: list[LoopMargins], gain_limit: float | None, figures: Mapping[float, PointFigures] | None = None
) -> tuple[str, tuple[str, ...], tuple[tuple[object, ...], ...]]:
    """Gain, phase and delay margins per speed of the loop broken at the plant input; a
    margin below what the spec's Ms limit implies (``gain_limit``: Ms / (Ms - 1)) shaded;
    with ``figures`` (a point's figures per speed, km/h) the outer loop's own Ms and the
    inner loop's alone beside them (``-`` without an inner loop), red where their spec
    fails, and the delay margin red where ``specs.min_delay_margin_s`` fails."""
    figures = figures or {}
    header = (
        "V km/h",
        "gain margin dB",
        "phase crossover rad/s",
        "phase margin deg",
        "gain crossover rad/s",
        "delay margin ms",
        "delay margin periods",
        "Ms = 1 / min |1 + L|",
        "outer-loop Ms",
        "inner-loop Ms",
        "closed loop",
    )
    rows = []
    for margin in margins:
        gain_db = f"{margin.gain_margin_db:.3g}" if math.isfinite(margin.gain_margin) else "none (inf)"
        low = gain_limit is not None and margin.gain_margin < gain_limit
        at_speed = figures.get(margin.speed_kmh)
        short = at_speed is not None and at_speed.checks.get("delay_margin") is False
        delay = f"{1e3 * margin.delay_margin_s:.3g}" if math.isfinite(margin.delay_margin_s) else "inf"
        inner = at_speed if at_speed is not None and at_speed.inner_max_sensitivity is not None else None
        rows.append(
            (
                speed_label(margin.speed_kmh),
                (gain_db, "near" if low else ""),
                _three_digits(margin.phase_crossover_rad_s),
                _three_digits(margin.phase_margin_deg),
                _three_digits(margin.gain_crossover_rad_s),
                (f"{delay} ✗", "fail") if short else delay,
                f"{margin.delay_margin_samples:.3g}" if math.isfinite(margin.delay_margin_s) else "inf",
                format_figure(margin.max_sensitivity),
                _checked_cell(at_speed, "outer_max_sensitivity", "outer_sensitivity"),
                _checked_cell(inner, "inner_max_sensitivity", "inner_sensitivity"),
                ("stable", "") if margin.stable else ("UNSTABLE", "fail"),
            )
        )
    caption = (
        "margins of the loop broken at the plant input (python-control stability_margins, design model); "
        "the outer loop's own Ms (broken at the lateral reading, the inner loop closed) and the inner loop's "
        "alone (the outer loop open), from the figures code"
    )
    return (caption, header, tuple(rows))
