"""`tuner report DIR`: the plotted data are the figures code's numbers; the page is
self-contained and opens in a real browser; a bad DIR exits 2, a stale spec 1.

Reference numbers come from :func:`tuner.model.evaluate.evaluate` (what ``tune`` reports and
``check`` gates on) on the committed ``results/t2000/gains.yaml``, at the gains its
schedule gives each speed (:func:`tuner.results.interpolation.gains_at_speed`, the controller's
interpolation), and, so that a fault shared by the plots' data and the code they call
cannot pass, from what ``tune`` wrote into ``results/t2000``: ``figures.json`` (which
``tuner check`` verifies against the independent model) and
``schedule_verification.csv``, at gains interpolated here with ``numpy.interp``.
"""

from __future__ import annotations

import base64
import csv
import hashlib
import io
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image

from tests.helpers import T2000_RESULTS, T2000_SPEC, paper_form, run_tuner
from tests.helpers.headless import INSTALL, chromium_path, open_page
from tuner.model.evaluate import evaluate
from tuner.report.plotdata import HEAT_ROWS, box_cells, grid_cells, heat_grid, loop_shape, report_speeds, time_history
from tuner.report.plots.heatmaps import heatmap_figure
from tuner.report.plots.loop_shapes import loop_shapes_figure
from tuner.report.plots.robustness import box_figure
from tuner.report.plots.time_history import time_history_figure
from tuner.results.gains import read_gains_file
from tuner.results.interpolation import gains_at_speed
from tuner.spec.schema import Spec, load_spec

ROOT = Path(__file__).resolve().parents[2]
SPEC = T2000_SPEC
RESULTS = T2000_RESULTS  # frozen with its spec (tests/data/README.md)


@pytest.fixture(scope="module")
def spec() -> Spec:
    """The spec of the frozen results the tests here read (tests/data/t2000/t2000.yaml)."""
    return load_spec(T2000_SPEC)


@pytest.fixture(scope="module")
def record(spec):
    return read_gains_file(RESULTS / "gains.yaml", spec.controller.structure)


# figures.json holds the tune's figures of the unrounded gains; gains.yaml keeps 10
# significant digits, which moves a figure by up to 4e-10 (relative)
CLAIMED = 1e-8


@pytest.fixture(scope="module")
def claimed():
    """``results/t2000/figures.json``'s points by ``(speed_kmh, radius_m)``."""
    document = json.loads((RESULTS / "figures.json").read_text(encoding="utf-8"))
    return {(point["speed_kmh"], point["radius_m"]): point for point in document["points"]}


def _interpolated(record, speed_kmh: float) -> dict[str, float]:
    """The schedule's gains at a speed, clamped linear interpolation by numpy, not the tool's."""
    speeds = [row["speed_kmh"] for row in record.schedule]
    return {key: float(np.interp(speed_kmh, speeds, [row[key] for row in record.schedule])) for key in record.gains}


def _line(figure, gid: str):
    (line,) = [line for axis in figure.axes for line in axis.get_lines() if line.get_gid() == gid]
    return line


def test_plotted_lateral_peak_is_the_reported_one(spec, record, claimed):
    # The worst case of results/t2000 (18 km/h on R = 20 m, 4.784 mm in docs/t2000.md) and
    # the other curves at 18 km/h: the peak of the drawn y(t) is tuner.model.evaluate' figure,
    # and the one tune wrote into figures.json.
    gains = gains_at_speed(record, 18.0)
    assert gains == pytest.approx(_interpolated(record, 18.0), rel=1e-15)
    reported = {point.radius_m: point for point in evaluate(spec, gains, [18.0]).points}
    for curve in spec.track.curves:
        figure = time_history_figure(spec, time_history(spec, gains, 18.0, curve), None, "test")
        drawn = _line(figure, "tuned:lateral_mm").get_ydata()
        assert np.max(np.abs(drawn)) == pytest.approx(reported[curve.radius_m].lateral_peak_mm, rel=1e-12)
        written = claimed[(18.0, curve.radius_m)]
        assert np.max(np.abs(drawn)) == pytest.approx(written["lateral_peak_mm"], rel=CLAIMED)
        stroke = _line(figure, "tuned:stroke_mm").get_ydata()
        assert np.max(np.abs(stroke)) == pytest.approx(reported[curve.radius_m].stroke_peak_mm, rel=1e-12)
        assert np.max(np.abs(stroke)) == pytest.approx(written["stroke_peak_mm"], rel=CLAIMED)
    # the paper's eq. 20 gains (the spec's controller.gains) on the same axes: their peak too,
    # run in the form the paper analyses them (paper_form: series), where benchmarks/README.md gives it
    paper = dict(spec.controller.gains)
    series = paper_form(spec)
    worst = spec.track.curves[0]
    figure = time_history_figure(
        spec, time_history(spec, gains, 18.0, worst), time_history(series, paper, 18.0, worst), "test"
    )
    paper_peak = evaluate(series, paper, [18.0]).points[0].lateral_peak_mm
    assert np.max(np.abs(_line(figure, "paper:lateral_mm").get_ydata())) == pytest.approx(paper_peak, rel=1e-12)
    # benchmarks/README.md, "Three designs of t2000" (benchmarks/designs.py): 67.145 mm
    assert np.max(np.abs(_line(figure, "paper:lateral_mm").get_ydata())) == pytest.approx(67.145, abs=5e-4)
    assert paper_peak > spec.specs.lateral_peak_mm  # docs/figures.md: eq. 20 misses 8 mm at 18 km/h
    assert _line(figure, "paper:lateral_mm").get_label() == "spec's gains"  # not "eq. 20" for every spec


def test_plotted_ms_is_the_reported_one(spec, record, claimed):
    # |S| drawn at each grid speed peaks at the Ms tuner.model.evaluate reports (1.8, active at
    # 18 km/h in docs/t2000.md); the bandwidth crossings sit at the reported bandwidths. Each
    # is also the figure tune wrote into figures.json.
    for speed in spec.operating.speeds_kmh:
        gains = gains_at_speed(record, speed)
        point = evaluate(spec, gains, [speed]).points[0]
        figure = loop_shapes_figure(spec, loop_shape(spec, gains, speed))
        written = claimed[(float(speed), point.radius_m)]
        drawn = {
            "max_sensitivity": _line(figure, "sensitivity-peak").get_ydata()[0],
            "noise_gain": np.max(_line(figure, "noise").get_ydata()),
            "outer_bandwidth_rad_s": _line(figure, "outer-crossing").get_xdata()[0],
            "inner_bandwidth_rad_s": _line(figure, "inner-crossing").get_xdata()[0],
        }
        for key, value in drawn.items():
            # the noise line is sampled: its largest sample is within 1e-9 of the peak (above)
            assert value == pytest.approx(written[key], rel=CLAIMED + (1e-9 if key == "noise_gain" else 0)), key
        assert np.max(_line(figure, "sensitivity").get_ydata()) == pytest.approx(point.max_sensitivity, rel=1e-9)
        assert _line(figure, "sensitivity-peak").get_ydata()[0] == pytest.approx(point.max_sensitivity, rel=1e-12)
        assert np.max(_line(figure, "noise").get_ydata()) == pytest.approx(point.noise_gain, rel=1e-9)
        assert _line(figure, "outer-crossing").get_xdata()[0] == pytest.approx(point.outer_bandwidth_rad_s, rel=1e-12)
        assert _line(figure, "inner-crossing").get_xdata()[0] == pytest.approx(point.inner_bandwidth_rad_s, rel=1e-12)
        omega = _line(figure, "outer").get_xdata()
        outer = _line(figure, "outer").get_ydata()
        crossing = np.interp(point.outer_bandwidth_rad_s, omega, outer)
        assert crossing == pytest.approx(1 / np.sqrt(2), rel=1e-9)  # -3 dB at the reported bandwidth


def test_heat_map_and_box_cells_are_the_figures_codes(spec, record, claimed):
    # The heat map's lateral-peak image holds tuner.model.evaluate' peaks at every speed x
    # curve: results/t2000 has 67 report speeds, more than HEAT_ROWS, so consecutive speeds
    # share a row and the row holds the highest peak of its speeds on each curve.
    with (RESULTS / "schedule_verification.csv").open(encoding="utf-8", newline="") as stream:
        verified = {  # at the report's speeds, which are rounded to 9 decimals (report_speeds)
            round(float(row["speed_kmh"]), 9): float(row["lateral_peak_mm"])
            for row in csv.DictReader(stream)
            if row["plant"] == "nominal"
        }
    speeds = report_speeds(spec, record, list(verified))  # as the page: grid, breakpoints, verified speeds
    cells = grid_cells(spec, record, speeds)
    figure = heatmap_figure(spec, cells)
    (image,) = [image for axis in figure.axes for image in axis.get_images() if image.get_gid() == "lateral-peak"]
    rows = heat_grid(cells).rows
    assert len(speeds) == 67 and len(rows) == image.get_array().shape[0] <= HEAT_ROWS
    assert [speed for row in rows for speed in row.speeds_kmh] == speeds  # every speed once, in order
    evaluated = {
        speed: [p.lateral_peak_mm for p in evaluate(spec, gains_at_speed(record, speed), [speed]).points]
        for speed in speeds
    }
    for index, row in enumerate(rows):
        expected = np.max([evaluated[speed] for speed in row.speeds_kmh], axis=0)
        np.testing.assert_allclose(image.get_array()[index], expected, rtol=1e-12)
    # independently of the figures code the heat map calls: the grid speeds' peaks are
    # figures.json's, and each row's worst peak over the curves is the worst the tune's
    # verification wrote for its speeds (schedule_verification.csv, 6 significant digits)
    assert set(verified) == set(speeds)
    for speed in spec.operating.speeds_kmh:
        written = [claimed[(float(speed), curve.radius_m)]["lateral_peak_mm"] for curve in spec.track.curves]
        np.testing.assert_allclose(evaluated[float(speed)], written, rtol=CLAIMED)
    for index, row in enumerate(rows):
        worst = max(verified[speed] for speed in row.speeds_kmh)
        assert np.max(image.get_array()[index]) == pytest.approx(worst, rel=5e-6)
    # the labels: 3 significant digits, a range where a row holds several speeds, 8 pt
    (axis, *_) = [axis for axis in figure.axes if axis.get_images() and axis.get_images()[0] is image]
    labels = [label.get_text() for label in axis.get_yticklabels()]
    assert labels[0] == "6-6.36" and labels[-1] == "18"  # 6, 6.18182, 6.36364 km/h; 18 km/h alone
    for label in labels:
        assert all(len(number.replace(".", "").lstrip("0")) <= 3 for number in label.split("-")), label
    assert {label.get_fontsize() for label in axis.get_yticklabels()} == {8}
    # the worst cells are framed: the highest peak (18 km/h on R = 20 m, docs/t2000.md's worst
    # case) on the left, the lowest margin on the right, each at its own row and column
    frames = {patch.get_gid(): patch for axis in figure.axes for patch in axis.patches}
    worst_margin = min(cells, key=lambda cell: cell.margin)
    highest = max(cells, key=lambda cell: cell.figures.lateral_peak_mm)
    assert (highest.figures.speed_kmh, highest.figures.radius_m) == (18.0, 20.0)
    for gid, cell in (("highest-peak", highest), ("worst-margin", worst_margin)):
        row = next(i for i, r in enumerate(rows) if cell.figures.speed_kmh in r.speeds_kmh)
        column = [curve.radius_m for curve in sorted(spec.track.curves, key=lambda c: c.radius_m)].index(
            cell.figures.radius_m
        )
        assert frames[gid].get_xy() == (column - 0.5, row - 0.5), gid
    # The box map at tau x1, speed x1 is the nominal grid: its worst Ms and peak are those
    # of tuner.model.evaluate over the grid speeds.
    (cell,) = box_cells(spec, record, [1.0], [1.0])
    nominal = [p for s in spec.operating.speeds_kmh for p in evaluate(spec, gains_at_speed(record, s), [s]).points]
    assert cell.max_sensitivity == pytest.approx(max(p.max_sensitivity for p in nominal), rel=1e-12)
    assert cell.lateral_peak_mm == pytest.approx(max(p.lateral_peak_mm for p in nominal), rel=1e-12)
    assert cell.max_sensitivity == pytest.approx(max(p["max_sensitivity"] for p in claimed.values()), rel=CLAIMED)
    assert cell.lateral_peak_mm == pytest.approx(max(p["lateral_peak_mm"] for p in claimed.values()), rel=CLAIMED)
    (drawn,) = [i for axis in box_figure(spec, [cell]).axes for i in axis.get_images() if i.get_gid() == "box-ms"]
    assert drawn.get_array()[0, 0] == pytest.approx(cell.max_sensitivity, rel=1e-12)


# -- the page ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """``tuner report`` of a copy of results/t2000, run once for the page tests."""
    base = tmp_path_factory.mktemp("report")
    directory = base / "t2000"
    shutil.copytree(RESULTS, directory, ignore=shutil.ignore_patterns("report"))
    spec_path = base / "t2000.yaml"
    shutil.copy(SPEC, spec_path)
    completed = run_tuner("report", str(directory), "--spec", str(spec_path), cwd=base)
    return directory, spec_path, completed


def test_report_writes_one_self_contained_page_and_the_pngs(built):
    directory, spec_path, completed = built
    assert completed.returncode == 0, completed.stderr
    page = directory / "report" / "index.html"
    assert re.search(rf"wrote {re.escape(str(page))} \(\d+ kB\)", completed.stdout), completed.stdout
    html = page.read_text(encoding="utf-8")
    sources = re.findall(r'<img[^>]*\ssrc="([^"]*)"', html)
    # 3 time histories, 3 loop shapes (one per grid speed), the Bode plot, heat map, schedule,
    # the box map, the Monte Carlo histogram when the directory holds a certificate, and the
    # worst speed change's time history when the spec lists speed changes (t2000 lists two)
    certificate = (directory / "robustness.json").exists() or (directory / "check.json").exists()
    changes = bool(load_spec(spec_path).track.speed_changes)
    assert changes and len(sources) == 10 + certificate + changes
    assert all(source.startswith("data:image/png;base64,") for source in sources)
    assert not re.search(r"(src|href)=\"(https?:|//)", html) and "<script" not in html and "<link" not in html
    embedded = {base64.b64decode(source.split(",", 1)[1]) for source in sources}
    files = sorted(path.name for path in (directory / "report").glob("*.png"))
    assert {path.read_bytes() for path in (directory / "report").glob("*.png")} == embedded
    assert "time_worst.png" in files and "loop_18kmh.png" in files and "heatmap.png" in files
    assert "speed_change_worst.png" in files and "Speed changes through a curve" in html
    # provenance: the spec's sha256, the solver's status, the command behind every figure
    recorded = yaml.safe_load((directory / "gains.yaml").read_text())
    assert recorded["spec_sha256"] in html and recorded["solver"]["status"] in html and recorded["verdict"] in html
    for name in files:
        assert f"--figure {name.removesuffix('.png')}" in html
    # without a certificate the Monte Carlo panel says so instead
    assert ("robustness_monte_carlo.png" in files) if certificate else ("No Monte Carlo samples" in html)
    assert "bode.png" in files and "Stability margins at the plant input" in html


def _visible_text(html: str) -> str:
    """The page's text as a reader sees it: no tags, no data URIs, entities decoded."""
    import html as entities

    return entities.unescape(re.sub(r"<[^>]+>", " ", re.sub(r'src="data:[^"]*"', "", html)))


def test_report_names_the_comparison_and_the_worst_cell_and_prints_no_none(built, spec, record):
    directory, _, completed = built
    assert completed.returncode == 0, completed.stderr
    text = _visible_text((directory / "report" / "index.html").read_text(encoding="utf-8"))
    # the comparison is the spec's own controller.gains (t2000.yaml: eq. 20's), named by them
    assert "eq. 20 gains" not in text
    assert "spec's gains kp1 0.38, ki1 0.159, kp2 0.5, ki2 7, tau_f_s 3" in text
    # the heat map's caption names the worst cell: results/t2000's smallest margin on the
    # page's grid is the bandwidth ratio's at 18 km/h on R = 20 m (docs/t2000.md, "The report's margins":
    # +0.68% bandwidth_ratio, the ratio 5.034 near the window's lower edge)
    with (RESULTS / "schedule_verification.csv").open(encoding="utf-8", newline="") as stream:
        verified = [float(row["speed_kmh"]) for row in csv.DictReader(stream)]
    cells = grid_cells(spec, record, report_speeds(spec, record, verified))
    worst = min(cells, key=lambda cell: cell.margin)
    assert (worst.figures.speed_kmh, worst.figures.radius_m, worst.margin_spec) == (18.0, 20.0, "bandwidth_ratio")
    assert f"{100 * worst.margin:+.3g}" == "+0.68"
    assert "Framed: the worst cell, +0.68% (bandwidth_ratio) at 18 km/h on R = 20 m" in text
    # no None anywhere (the box search's speed-only rows had "R m: None")
    assert "None" not in text and "every curve" in text
    # provenance: the versions of CasADi, IPOPT (its library's file name in CasADi's
    # package, independently of the GetIpoptVersion call the page makes), numpy, python-control
    from importlib.metadata import version

    import casadi

    (library,) = [p.name for p in Path(casadi.__file__).parent.glob("libipopt.so.*.*.*")]
    ipopt = library.removeprefix("libipopt.so.")
    report_row = re.search(r"software of this report\s+(.*)", text).group(1)
    for name, package in (("casadi", "casadi"), ("numpy", "numpy"), ("python-control", "control")):
        assert f"{name} {version(package)}" in report_row
    assert f"IPOPT {ipopt}" in report_row
    recorded = yaml.safe_load((directory / "gains.yaml").read_text())["software"]
    assert f"casadi {recorded['casadi']}" in text and f"control {recorded['control']}" in text


def test_report_opens_in_headless_chromium(built):
    # The page loads from disk in a real browser, every image decodes, the
    # console stays clean, nothing is fetched but the file and its data URIs, and the
    # screenshot is a picture (a blank page has one or two colours).
    directory, _, completed = built
    assert completed.returncode == 0, completed.stderr
    if chromium_path() is None:
        pytest.fail(f"chromium is required for this test and is not installed: run `{INSTALL}`")
    load = open_page(directory / "report" / "index.html")
    assert load.errors == []
    assert len(load.images) == len(list((directory / "report").glob("*.png"))) >= 10
    assert all(image["complete"] and image["naturalWidth"] > 0 for image in load.images), load.images
    assert all(url.startswith(("file:", "data:")) for url in load.requests), load.requests
    screenshot = Image.open(io.BytesIO(load.screenshot_png)).convert("RGB")
    colours = screenshot.getcolors(maxcolors=1 << 20)
    assert screenshot.width > 0 and len(colours) > 50


def test_report_tables_fit_a_1400_pixel_page(built):
    # At a 1400 px wide window no table is wider than its box (each sits in a
    # scrolling div.wide, which would hide that from the page's own width) and the page
    # does not scroll sideways.
    directory, _, completed = built
    assert completed.returncode == 0, completed.stderr
    if chromium_path() is None:
        pytest.fail(f"chromium is required for this test and is not installed: run `{INSTALL}`")
    expressions = {
        "overflow": "Array.from(document.querySelectorAll('div.wide')).map(d => d.scrollWidth - d.clientWidth)",
        "tables": "document.querySelectorAll('div.wide table').length",
        "page": "[document.documentElement.scrollWidth, window.innerWidth]",
    }
    load = open_page(directory / "report" / "index.html", window=(1400, 1000), expressions=expressions)
    assert load.errors == []
    values = load.values
    assert values["tables"] == len(values["overflow"]) >= 4  # margins, box search, models or note, provenance, full
    assert max(values["overflow"]) <= 0, values["overflow"]
    assert values["page"][0] <= values["page"][1] == 1400, values["page"]


def test_one_figure_is_redrawn_by_its_command(built, tmp_path):
    directory, spec_path, _ = built
    target = tmp_path / "copy"
    shutil.copytree(directory, target)
    (target / "report" / "heatmap.png").unlink()
    before = (target / "report" / "index.html").read_bytes()
    completed = run_tuner("report", str(target), "--spec", str(spec_path), "--figure", "heatmap", cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    assert (target / "report" / "heatmap.png").read_bytes() == (directory / "report" / "heatmap.png").read_bytes()
    assert (target / "report" / "index.html").read_bytes() == before


# -- exit codes as tuner check ------------------------------------------------------------


def _copy(tmp_path: Path) -> tuple[Path, Path]:
    directory = tmp_path / "t2000"
    shutil.copytree(RESULTS, directory, ignore=shutil.ignore_patterns("report"))
    spec_path = tmp_path / "t2000.yaml"
    shutil.copy(SPEC, spec_path)
    return directory, spec_path


def _rejected(completed, code: int, *named: str) -> None:
    lines = completed.stderr.strip().splitlines()
    assert completed.returncode == code, completed.stdout + completed.stderr
    assert len(lines) == 1 and all(name in lines[0] for name in named), completed.stderr
    assert completed.stdout == ""


def test_missing_directory_or_gains_file_exits_2(tmp_path):
    directory, spec_path = _copy(tmp_path)
    _rejected(run_tuner("report", str(tmp_path / "nowhere"), "--spec", str(spec_path)), 2, "nowhere")
    (directory / "gains.yaml").unlink()
    _rejected(run_tuner("report", str(directory), "--spec", str(spec_path)), 2, "gains.yaml")
    assert not (directory / "report").exists()


@pytest.mark.parametrize("tamper", ["gains", "figures", "verification", "yaml"])
def test_tampered_directory_exits_2_and_writes_nothing(tmp_path, tamper):
    directory, spec_path = _copy(tmp_path)
    gains_path = directory / "gains.yaml"
    record = yaml.safe_load(gains_path.read_text())
    if tamper == "gains":  # a gain that is not a positive number
        record["gains"]["kp1"] = -record["gains"]["kp1"]
        gains_path.write_text(yaml.safe_dump(record, sort_keys=False))
        named = "kp1"
    elif tamper == "figures":  # gains.yaml edited by hand: figures.json of the tune disagrees
        record["gains"]["kp1"] *= 1.5
        gains_path.write_text(yaml.safe_dump(record, sort_keys=False))
        named = "figures.json"
    elif tamper == "verification":  # a breakpoint dropped from the schedule, not from its verification
        record["schedule"].pop(1)
        gains_path.write_text(yaml.safe_dump(record, sort_keys=False))
        named = "schedule_verification.csv"
    else:
        gains_path.write_text("gains: [unclosed\n")
        named = "gains.yaml"
    _rejected(run_tuner("report", str(directory), "--spec", str(spec_path)), 2, named)
    assert not (directory / "report").exists()


def test_stale_spec_exits_1_and_writes_nothing(tmp_path):
    directory, spec_path = _copy(tmp_path)
    spec_path.write_text(spec_path.read_text() + "# edited after tuning\n")
    recorded = yaml.safe_load((directory / "gains.yaml").read_text())["spec_sha256"]
    current = hashlib.sha256(spec_path.read_bytes()).hexdigest()
    completed = run_tuner("report", str(directory), "--spec", str(spec_path))
    assert completed.returncode == 1
    lines = completed.stderr.strip().splitlines()
    assert len(lines) == 1 and recorded in lines[0] and current in lines[0]
    assert not (directory / "report").exists()


def test_monte_carlo_certificate_is_drawn_when_present(spec, record, tmp_path):
    # A certificate in DIR (robustness.json) adds the histogram; its margins are read as given.
    from tuner.report.inputs import read_report_inputs

    directory, _ = _copy(tmp_path)
    margins = [0.05, -0.01, 0.2, 0.0, 0.11]
    (directory / "robustness.json").write_text(json.dumps({"samples": [{"smallest_margin": m} for m in margins]}))
    inputs = read_report_inputs(directory, load_spec(SPEC))
    assert inputs.monte_carlo == tuple(margins) and inputs.monte_carlo_source == "robustness.json"
    from tuner.report.plots.robustness import monte_carlo_figure

    (axis,) = monte_carlo_figure(list(inputs.monte_carlo), inputs.monte_carlo_source).axes
    assert sum(axis.containers[0].datavalues) == len(margins)


def test_without_spec_the_default_must_exist(tmp_path):
    # --spec defaults to specs/<spec_name>.yaml in the working directory; absent: bad input
    directory, _ = _copy(tmp_path)
    _rejected(run_tuner("report", str(directory), cwd=tmp_path), 2, "--spec", "specs/t2000.yaml")


def test_the_tunes_box_search_is_tabled():
    # gains.yaml's robustness: record of a robust tune (worst point per gated spec) becomes
    # a table; a failing margin is shaded, an absent record gives none.
    from tuner.report.sections import box_search_table

    record = {
        "held": False,
        "worst": [
            {
                "spec": "lateral_peak",
                "speed_kmh": 18.0,
                "radius_m": 20.0,
                "plant": {"tau_scale": 0.7},
                "value": 2.3,
                "margin": 0.7125,
            },
            {
                "spec": "stroke_rate",
                "speed_kmh": 16.0,
                "radius_m": 20.0,
                "plant": {"tau_scale": 1.3},
                "value": 251.0,
                "margin": -0.004,
            },
        ],
    }
    _, header, rows = box_search_table(record)
    assert header[0] == "spec" and header[-1] == "margin"
    assert rows[0][-1] == ("+71.2%", "") and rows[1][-1] == ("-0.4%", "fail")
    assert box_search_table(None) is None and box_search_table({"worst": []}) is None


# -- margins at the plant input -------------------------------------------------------


def test_margins_agree_with_the_loops_own_frequency_response(spec, record):
    # The margins are python-control's on L, built from the loop's closed-loop matrices
    # opened at the applied stroke (tuner.report.margins). The loop's frequency function
    # (tuner.model.loop.LoopModel.frequency, written apart from the matrices) gives
    # |S| = 1 / |1 + L| directly, and closed forms tie it to each margin: at the gain
    # crossover |L| = 1 and the phase is -180 + PM, so |1 + L| = 2 sin(PM / 2); at the
    # phase crossover L = -1 / GM, so |1 + L| = 1 - 1 / GM; and min |1 + L| is 1 / Ms, the
    # Ms tuner.model.evaluate reports.
    from tuner.model.evaluate import design_plant, gain_vector
    from tuner.model.loop import loop_model
    from tuner.report.margins import loop_margins

    model = loop_model(spec.controller)
    for speed in (6.0, 18.0):
        gains = gains_at_speed(record, speed)
        margins = loop_margins(spec, gains, speed)
        omegas = np.array([[margins.gain_crossover_rad_s, margins.phase_crossover_rad_s]])
        sensitivity2 = np.array(
            model.frequency_map(2)(gain_vector(model, gains), design_plant(spec, speed), omegas)[0]
        ).ravel()
        return_difference = 1 / np.sqrt(sensitivity2)
        assert return_difference[0] == pytest.approx(2 * np.sin(np.radians(margins.phase_margin_deg) / 2), rel=1e-6)
        assert return_difference[1] == pytest.approx(1 - 1 / margins.gain_margin, rel=1e-6)
        point = evaluate(spec, gains, [speed]).points[0]
        assert margins.max_sensitivity == pytest.approx(point.max_sensitivity, rel=1e-5)
        assert margins.stable
        # the delay margin is the phase margin over the gain crossover (s)
        assert margins.delay_margin_s == pytest.approx(np.radians(margins.phase_margin_deg) / omegas[0, 0], rel=1e-12)
    # results/t2000 (the cascade) at 18 km/h, this computation (a regression pin, re-read when
    # results/t2000 is re-tuned; docs/t2000.md, "The report's margins": 46 deg, 9.78 dB): PM 45.97 deg
    assert margins.phase_margin_deg == pytest.approx(45.97, abs=0.01)
    assert margins.gain_margin_db == pytest.approx(9.78, abs=0.01)


def test_one_more_period_of_delay_takes_one_period_off_the_delay_margin(spec, record):
    # A period of computational delay multiplies L by z^-1: |L| and so the gain crossover
    # are unchanged and the phase there drops by w_gc Ts, so the delay margin PM / w_gc
    # drops by exactly Ts. Without delay the stroke column is read from the one-period
    # loop (tuner.report.margins); both paths are held by this.
    from tuner.report.margins import loop_margins

    gains = gains_at_speed(record, 12.0)
    delays = {}
    for samples in (0, 1, 2):
        controller = spec.controller.model_copy(update={"delay_samples": samples})
        delays[samples] = loop_margins(spec.model_copy(update={"controller": controller}), gains, 12.0)
    period = spec.controller.sample_time_s
    # (the frequency response is interpolated between grid points: equal to 1e-7)
    assert delays[0].gain_crossover_rad_s == pytest.approx(delays[2].gain_crossover_rad_s, rel=1e-7)
    assert delays[0].delay_margin_s - delays[1].delay_margin_s == pytest.approx(period, rel=1e-6)
    assert delays[1].delay_margin_s - delays[2].delay_margin_s == pytest.approx(period, rel=1e-6)


@pytest.mark.parametrize("delay_samples", [0, 1, 3])
def test_the_thinned_grid_gives_the_margins_of_the_whole_grid(spec, record, monkeypatch, delay_samples):
    # stability_margins is handed the judged grid thinned away from every place it searches
    # (tuner.report.margins._judged_points); on the whole grid it is the reference. Measured on
    # t2000's 67 report speeds: equal to 2e-15 relative; held here to 1e-12, with gains
    # scaled by 3 too (the closed loop unstable with one period of delay or more).
    from dataclasses import asdict

    from tuner.report import margins as module

    controller = spec.controller.model_copy(update={"delay_samples": delay_samples})
    delayed = spec.model_copy(update={"controller": controller})
    cases = [(speed, scale) for speed in (6.0, 12.0, 18.0) for scale in (1.0, 3.0)]

    def margins(speed, scale):
        gains = {
            key: value * (scale if key != "tau_f_s" else 1) for key, value in gains_at_speed(record, speed).items()
        }
        return asdict(module.loop_margins(delayed, gains, speed))

    thinned = [margins(*case) for case in cases]
    monkeypatch.setattr(module, "_judged_points", lambda values: np.arange(values.size))
    for case, got in zip(cases, thinned, strict=True):
        assert got == pytest.approx(margins(*case), rel=1e-12, nan_ok=True), case


def test_bode_plot_draws_the_margins_it_tables(spec, record):
    # |L| crosses 0 dB at the gain crossover, the phase there is -180 + PM, and the
    # phase-margin bar spans exactly that; the gain-margin bar reaches -GM dB.
    from tuner.report.margins import loop_response
    from tuner.report.plots.bode import bode_figure

    response = loop_response(spec, gains_at_speed(record, 18.0), 18.0)
    figure = bode_figure([response])
    margins, name = response.margins, "18 km/h"
    magnitude, phase = _line(figure, f"magnitude:{name}"), _line(figure, f"phase:{name}")
    at = margins.gain_crossover_rad_s
    assert np.interp(at, magnitude.get_xdata(), magnitude.get_ydata()) == pytest.approx(0, abs=1e-4)
    assert np.interp(at, phase.get_xdata(), phase.get_ydata()) == pytest.approx(
        margins.phase_margin_deg - 180, abs=1e-3
    )
    assert list(_line(figure, f"phase-margin:{name}").get_ydata()) == [-180, margins.phase_margin_deg - 180]
    assert list(_line(figure, f"gain-margin:{name}").get_ydata()) == [0, -margins.gain_margin_db]


# -- the check's record on the page ------------------------------------------------------


@pytest.fixture(scope="module")
def checked(tmp_path_factory):
    """The small spec with a robustness box of 6 samples over tau x0.9-1.1, tuned on the
    nominal plant, then ``tuner check``ed (which stores check.json) and reported."""
    from tests.helpers.small_spec import small_spec_data, write_small_spec

    base = tmp_path_factory.mktemp("checked")
    data = small_spec_data()
    data["robustness"] = {
        "tau_scale": [0.9, 1.1],
        "speed_scale": [1.0, 1.0],
        "tune": "nominal",
        "samples": 6,
        "gated_specs": ["stable", "lateral_peak"],
    }
    spec_path = write_small_spec(base / "boxed.yaml", data)
    directory = base / "out"
    tuned = run_tuner("tune", str(spec_path), "-o", str(directory), cwd=base)
    assert tuned.returncode == 0, tuned.stderr
    check = run_tuner("check", str(spec_path), str(directory), cwd=base)
    report = run_tuner("report", str(directory), "--spec", str(spec_path), cwd=base)
    return directory, spec_path, check, report


def test_check_stores_what_it_printed_for_these_gains(checked):
    directory, _, check, _ = checked
    assert check.returncode == 0, check.stdout + check.stderr
    document = json.loads((directory / "check.json").read_text(encoding="utf-8"))
    gains = (directory / "gains.yaml").read_bytes()
    assert document["gains_sha256"] == hashlib.sha256(gains).hexdigest()
    assert document["spec_sha256"] == yaml.safe_load(gains)["spec_sha256"]
    assert document["pass"] is True and document["findings"] == []
    # each model's verdict line and the certificate, as printed (the console wraps at 80
    # columns: compare the words)
    printed = " ".join(check.stdout.split())
    for model in document["models"]:
        assert " ".join(model["verdict"].split()) in printed and model["pass"] is True
    assert {model["name"] for model in document["models"]} >= {"nominal", "harsh", "perturbed"}
    summary = document["robustness_summary"]  # print()ed, not wrapped: whole lines
    assert summary and set(summary) <= set(check.stdout.splitlines()) and summary[-1].startswith("robustness box:")
    robustness = document["robustness"]
    assert robustness["held"] is True and robustness["samples"] == 6 and len(robustness["sample_margins"]) == 6
    # gating stable holds the slowest decay over the box too (robustness.held_specs)
    assert {point["spec"] for point in robustness["worst"]} == {"stable", "slowest_decay", "lateral_peak"}


def test_report_shows_the_checks_record_and_its_samples(checked):
    directory, _, _, report = checked
    assert report.returncode == 0, report.stderr
    html = (directory / "report" / "index.html").read_text(encoding="utf-8")
    text = _visible_text(html)
    document = json.loads((directory / "check.json").read_text(encoding="utf-8"))
    assert "Independent check (tuner check)" in text and "check passed: every spec holds in every model" in text
    for model in document["models"]:
        assert model["verdict"] in text
    assert "robustness box certificate: 6 seeded samples" in text
    for point in document["robustness"]["worst"]:
        assert f"{100 * point['margin']:+.3g}%" in text
    # the histogram of the check's Monte Carlo samples, named by its source
    assert (directory / "report" / "robustness_monte_carlo.png").exists()
    assert "from check.json (tuner check)" in text and "No Monte Carlo samples" not in text and "None" not in text


def test_report_of_a_directory_checked_on_other_gains_says_to_recheck(checked, tmp_path):
    # a check.json whose gains sha256 is not that of gains.yaml (re-tuned since) is not shown
    directory, spec_path, _, _ = checked
    copy = tmp_path / "out"
    shutil.copytree(directory, copy, ignore=shutil.ignore_patterns("report"))
    document = json.loads((copy / "check.json").read_text(encoding="utf-8"))
    document["gains_sha256"] = "0" * 64
    (copy / "check.json").write_text(json.dumps(document), encoding="utf-8")
    completed = run_tuner("report", str(copy), "--spec", str(spec_path), cwd=tmp_path)
    assert completed.returncode == 0, completed.stderr
    text = _visible_text((copy / "report" / "index.html").read_text(encoding="utf-8"))
    assert "check.json judged other gains (gains sha256 000000000000..." in text and "re-run tuner check" in text
    assert "robustness box certificate" not in text
    (copy / "check.json").write_text("{not json", encoding="utf-8")  # unreadable: bad input, nothing written
    shutil.rmtree(copy / "report")
    _rejected(run_tuner("report", str(copy), "--spec", str(spec_path), cwd=tmp_path), 2, "check.json")
    assert not (copy / "report").exists()


def test_check_that_cannot_store_its_record_still_reports(checked, tmp_path):
    # The tests run as root, for whom a read-only directory is writable: check.json is made
    # a directory instead, which the atomic rename cannot replace (the same OSError path).
    directory, spec_path, check, _ = checked
    copy = tmp_path / "out"
    shutil.copytree(directory, copy, ignore=shutil.ignore_patterns("report"))
    (copy / "check.json").unlink()
    (copy / "check.json").mkdir()
    (copy / "check.json" / "keep").write_text("", encoding="utf-8")
    completed = run_tuner("check", str(spec_path), str(copy), cwd=tmp_path)
    assert completed.returncode == check.returncode == 0
    assert "check passed" in completed.stdout and "robustness box: every gated spec holds" in completed.stdout
    (line,) = [line for line in completed.stderr.splitlines() if "check.json" in line]
    assert line.startswith("tuner: check could not store its record:") and "cannot write" in line
    assert sorted(path.name for path in (copy / "check.json").iterdir()) == ["keep"]


@pytest.mark.parametrize(
    ("structure", "topology", "delay"),
    [
        ("PII", "series", 1),
        ("PII", "cascade", 0),
        ("F-PI", "series", 2),
        ("F-PII", "cascade", 1),
        ("F-PII", "series", 0),
    ],
)
@pytest.mark.parametrize("discretization", ["backward_euler", "tustin"])
def test_the_opened_loop_is_the_loop_the_model_closes(tmp_path, structure, topology, delay, discretization):
    # L from the closed-loop matrices opened at the applied stroke (tuner.report.margins)
    # against |S| = 1 / |1 + L| of the loop's own frequency function (tuner.model.loop,
    # written apart from the matrices), for every structure, topology and discretisation,
    # with and without the computational delay; the gains are eq. 20's (t2000.yaml)
    # regrouped per structure, the spec the small one.
    from tests.helpers.small_spec import small_spec_data, write_small_spec
    from tuner.model.evaluate import design_plant, gain_vector
    from tuner.model.loop import loop_model
    from tuner.report.margins import plant_input_loop

    data = small_spec_data(structure, topology, discretization)
    data["controller"]["delay_samples"] = delay
    spec = load_spec(write_small_spec(tmp_path / "spec.yaml", data))
    gains = {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0, "tau_f_s": 3.0}
    if structure == "F-PI":
        gains = {"kp": 0.2, "ki": 0.05, "tau_f_s": 1.0}
    gains = {key: gains[key] for key in spec.controller.gain_keys}
    model = loop_model(spec.controller)
    omegas = np.array([0.3, 3.0, 30.0, 200.0])
    sensitivity2 = model.frequency_map(omegas.size)(
        gain_vector(model, gains), design_plant(spec, 12.0), omegas[None, :]
    )
    loop = plant_input_loop(spec, gains, 12.0)
    opened = np.asarray(loop(np.exp(1j * omegas * spec.controller.sample_time_s)), complex).ravel()
    np.testing.assert_allclose(1 / np.abs(1 + opened), np.sqrt(np.array(sensitivity2[0]).ravel()), rtol=1e-12)
