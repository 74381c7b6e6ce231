"""One verdict everywhere, and output a person can read.

- ``tuner export`` refuses gains that ``check.json`` does not say the check passed (a
  failed check, a check of other gains, no check), and marks what it writes with
  ``--allow-unverified``;
- the report opens with the verdicts, a failed check among them, in a real browser;
- a cascade without ``specs.bandwidth_ratio`` is held to the default separation;
- a failed scheduled tune prints a screenful naming diagnosis.md, and the diagnosis is
  whole when the time limit stopped the tune;
- a closed stdout ends every command with 141, through a real pipe.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

import pytest
import yaml

from tests.helpers import ROOT, run_tuner
from tests.helpers.headless import INSTALL, chromium_path, open_page
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.core.progress import Progress
from tuner.runtime.display import StagePlan, status_display
from tuner.spec.schema import DEFAULT_BANDWIDTH_RATIO, load_spec

ENVIRONMENT = dict(os.environ, PYTHONPATH=str(ROOT))


@pytest.fixture(scope="module")
def failed_check(tmp_path_factory, small_tuned_once):
    """The small spec tuned (met), then its ``figures.json`` edited by hand (the lateral
    peak it claims halved), then ``tuner check`` run: the gains hold in every model, but
    the check does not reproduce what the directory claims (a finding about the gains'
    own figures), so it fails them."""
    base = tmp_path_factory.mktemp("failed_check")
    spec_path, directory = base / "small.yaml", base / "out"
    shutil.copy2(small_tuned_once / "small.yaml", spec_path)
    shutil.copytree(small_tuned_once / "out", directory)
    record = json.loads((small_tuned_once / "tune.json").read_text(encoding="utf-8"))
    tuned = subprocess.CompletedProcess(["tune"], record["returncode"], record["stdout"], record["stderr"])
    figures = json.loads((directory / "figures.json").read_text(encoding="utf-8"))
    figures["points"][0]["lateral_peak_mm"] /= 2
    (directory / "figures.json").write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    checked = run_tuner("check", str(spec_path), str(directory), cwd=base)
    return base, spec_path, directory, tuned, checked


def _copy(directory, target):
    shutil.copytree(directory, target, ignore=shutil.ignore_patterns("report"))
    return target


def test_export_refuses_after_a_failed_check(failed_check, tmp_path):
    _, _, directory, tuned, checked = failed_check
    assert tuned.returncode == 0, tuned.stdout[-2000:] + tuned.stderr
    assert checked.returncode == 1, checked.stdout[-2000:] + checked.stderr
    assert "tuner: check failed:" in checked.stderr and "figures.json" in checked.stderr
    record = json.loads((directory / "check.json").read_text(encoding="utf-8"))
    assert record["pass"] is False and all(model["pass"] for model in record["models"])
    copy = _copy(directory, tmp_path / "out")
    refused = run_tuner("export", str(copy))
    assert refused.returncode == 1 and refused.stdout == ""
    assert "tuner: export refused:" in refused.stderr and "tuner check failed (1 finding(s)" in refused.stderr
    assert "--allow-unverified" in refused.stderr
    before = {path.name: path.read_bytes() for path in copy.iterdir()}
    assert {name: (copy / name).read_bytes() for name in before} == before  # nothing written
    allowed = run_tuner("export", str(copy), "--allow-unverified")
    assert allowed.returncode == 0, allowed.stderr
    document = json.loads((copy / "schedule.json").read_text(encoding="utf-8"))
    assert (document["verified"], document["check"]) == (False, "failed")
    header = (copy / "schedule.h").read_text(encoding="utf-8")
    assert "#define TUNER_VERIFIED 0 " in header and "tuner check: failed" in header
    assert "NOT VERIFIED" in (copy / "schedule.st").read_text(encoding="utf-8")


def test_export_refuses_gains_the_check_did_not_judge(failed_check, tmp_path):
    # a check.json of an older gains.yaml says nothing of the gains there now, and no
    # check.json says nothing at all: both are "not checked", and refused
    _, _, directory, _, _ = failed_check
    copy = _copy(directory, tmp_path / "out")
    record = json.loads((copy / "check.json").read_text(encoding="utf-8"))
    record["pass"] = True  # a check that passed ...
    (copy / "check.json").write_text(json.dumps(record), encoding="utf-8")
    with (copy / "gains.yaml").open("a", encoding="utf-8") as stream:
        stream.write("# edited since the check\n")  # ... other bytes than these
    older = run_tuner("export", str(copy))
    assert older.returncode == 1, older.stderr
    assert "not checked:" in older.stderr and "judged other gains" in older.stderr
    (copy / "check.json").unlink()
    absent = run_tuner("export", str(copy))
    assert absent.returncode == 1 and "not checked: no check.json in" in absent.stderr
    recorded = yaml.safe_load((copy / "gains.yaml").read_text(encoding="utf-8"))["spec_path"]
    assert f"run tuner check {recorded} {copy}" in absent.stderr  # the spec gains.yaml names
    allowed = run_tuner("export", str(copy), "--allow-unverified", "--format", "json")
    assert allowed.returncode == 0, allowed.stderr
    document = json.loads((copy / "schedule.json").read_text(encoding="utf-8"))
    assert (document["verified"], document["check"]) == (False, "not checked")


def test_the_report_opens_with_the_failed_check(failed_check):
    base, spec_path, directory, _, _ = failed_check
    reported = run_tuner("report", str(directory), "--spec", str(spec_path), cwd=base)
    assert reported.returncode == 0, reported.stderr
    if chromium_path() is None:
        pytest.fail(f"chromium is required for this test and is not installed: run `{INSTALL}`")
    expressions = {
        "rows": "Array.from(document.querySelectorAll('#summary tr')).map(r => r.innerText)",
        "failing": "Array.from(document.querySelectorAll('#summary tr.verdict-fail th')).map(h => h.innerText)",
        "top": "document.querySelector('#summary').getBoundingClientRect().bottom",
        "first": "document.body.firstElementChild.nextElementSibling.id",
    }
    load = open_page(directory / "report" / "index.html", window=(1280, 800), expressions=expressions)
    assert load.errors == []
    values = load.values
    assert values["first"] == "summary"  # right under the title
    assert values["top"] < 800  # within the first screen
    rows = " | ".join(values["rows"])
    assert rows.startswith("tune\tmet") and "tuner check\tFAILED" in rows, rows
    assert "tightest margin\t" in rows and "schedule\tone gain set" in rows
    assert values["failing"] == ["tuner check"]


def test_a_cascade_without_a_window_is_held_apart(tmp_path):
    # A minimal spec: F-PII in a cascade, nothing but the lateral allowance. Without a
    # window nothing would keep the outer loop slower than the inner one; a cascade is
    # held to inner / outer >= 5 by default, and says so.
    text = """\
name: minimal
vehicle: {wheelbase_m: 6.5, sensor_offset_m: 0.36, lever_m: 0.78}
actuator: {time_constant_s: 0.023}
controller: {structure: F-PII, topology: cascade, sample_time_s: 0.01}
track: {curves: [{radius_m: 20, angle_deg: 37}]}
operating: {speeds_kmh: [6, 18]}
specs: {lateral_peak_mm: 6}
solver: {starts: 1, workers: 1}
"""
    spec_path = tmp_path / "minimal.yaml"
    spec_path.write_text(text, encoding="utf-8")
    assert load_spec(spec_path).specs.bandwidth_ratio == DEFAULT_BANDWIDTH_RATIO == (5.0, 1000.0)
    off = tmp_path / "off.yaml"
    off.write_text(text.replace("{lateral_peak_mm: 6}", "{lateral_peak_mm: 6, bandwidth_ratio: off}"))
    assert load_spec(off).specs.bandwidth_ratio is None
    series = tmp_path / "series.yaml"
    series.write_text(text.replace("topology: cascade", "topology: series"))
    assert load_spec(series).specs.bandwidth_ratio is None  # one loop: no ratio to hold
    tuned = run_tuner("tune", str(spec_path), "-o", str(tmp_path / "out"), "--time-limit", "240", cwd=tmp_path)
    assert tuned.returncode in (0, 1), tuned.stderr
    output = " ".join(tuned.stdout.split())
    # printed as a default, --time-limit or not
    assert "bandwidth ratio >= 5 [default: the spec of a cascade sets no specs.bandwidth_ratio" in output
    assert "Ms <= 2 (gain margin >= 2, phase margin >= 29 deg) [default" in output
    figures = json.loads((tmp_path / "out" / "figures.json").read_text(encoding="utf-8"))
    for point in figures["points"]:
        assert point["inner_bandwidth_rad_s"] > point["outer_bandwidth_rad_s"], point  # the outer loop is slower
    verdict = yaml.safe_load((tmp_path / "out" / "gains.yaml").read_text(encoding="utf-8"))
    if tuned.returncode == 0:
        assert all(point["bandwidth_ratio"] >= 5.0 for point in figures["points"]), figures["points"]
    else:  # not met: it says why, and the ratio is among the reasons or holds
        ratios_hold = all(point["bandwidth_ratio"] >= 5.0 for point in figures["points"])
        assert ratios_hold or any("bandwidth_ratio" in reason for reason in verdict["verdict_reasons"])


def test_a_failed_scheduled_tune_prints_a_screenful_and_names_its_diagnosis(tmp_path):
    # A schedule over 6-18 km/h with a lateral allowance (0.65 mm) that 18 km/h cannot
    # hold: the breakpoint at 18 km/h fails alone from every start, the tune stops there,
    # and what it prints is a screenful ending with the diagnosis's path.
    data = small_spec_data()
    data["name"] = "tight"
    data["operating"] = {"speeds_kmh": [6, 18], "schedule_step_kmh": 6}
    data["specs"]["lateral_peak_mm"] = 0.65
    spec_path = write_small_spec(tmp_path / "tight.yaml", data)
    tuned = run_tuner("tune", str(spec_path), "-o", "out", "--time-limit", "60", cwd=tmp_path)
    assert tuned.returncode == 1, tuned.stdout + tuned.stderr
    lines = tuned.stdout.splitlines()
    assert len(lines) <= 40, tuned.stdout
    assert lines[-1] == f"diagnosis: {tmp_path / 'out' / 'diagnosis.md'}"
    assert any(line.startswith("  - infeasible from every start (18 km/h alone") for line in lines), tuned.stdout
    assert any(
        line.startswith("not met for ") and "reasons (all in diagnosis.md); the first 3:" in line for line in lines
    )
    assert any("more failing points (diagnosis.md, schedule_verification.csv)" in line for line in lines)
    diagnosis = (tmp_path / "out" / "diagnosis.md").read_text(encoding="utf-8")
    assert "**Not a proof: infeasible from every start.**" in diagnosis
    speeds_table = diagnosis.split("Each speed alone")[1]
    rows = [line for line in speeds_table.splitlines() if line.startswith("| ") and "km/h" not in line]
    assert rows and all(" | " in row for row in rows)  # a row per speed, not an empty header
    assert any(row.startswith("| 18 |") and row.split("|")[2].strip() == "infeasible" for row in rows), speeds_table


def test_off_a_terminal_a_long_stage_prints_a_line_every_heartbeat(tmp_path):
    from tuner.core.console import PipeConsole

    log = tmp_path / "log.txt"
    with log.open("w", encoding="utf-8") as stream:
        # narrower than a line: a progress line is still one line of the log
        console = PipeConsole(file=stream, force_terminal=False, width=40)
        plan = StagePlan(["the one gain set", "the verdict"])
        with status_display(console, "tuning", plan, 300.0, heartbeat_s=0.5) as status:
            status.stage("the one gain set", "2 starts over 9 operating points")
            time.sleep(2.2)  # a long stage: four heartbeats
            status.stage(Progress("the verdict", "the screen").stage, "the screen")
    lines = log.read_text(encoding="utf-8").splitlines()
    beats = [line for line in lines if line.endswith(": 2 starts over 9 operating points")]
    assert lines[0].startswith("stage 1 of 2 (the one gain set), 0:00 of the 5:00 budget")
    assert 3 <= len(beats) <= 5, lines
    assert lines[-1].startswith("stage 2 of 2 (the verdict)")
    assert all(line.startswith("stage ") for line in lines), lines


def _closed_pipe(*arguments: str, cwd) -> int:
    """Run ``tuner ARGUMENTS`` with stdout a pipe whose reader has already gone."""
    reader, writer = os.pipe()
    os.close(reader)
    try:
        completed = subprocess.run(
            [sys.executable, "-m", "tuner", *arguments],
            stdout=writer,
            stderr=subprocess.PIPE,
            cwd=cwd,
            env=ENVIRONMENT,
            timeout=600,
        )
    finally:
        os.close(writer)
    assert completed.stderr == b"", completed.stderr.decode()
    return completed.returncode


def test_a_closed_pipe_is_exit_141_for_every_command(failed_check, tmp_path):
    _, spec_path, directory, _, _ = failed_check
    copy = _copy(directory, tmp_path / "out")
    spec_copy = shutil.copy(spec_path, tmp_path / "small.yaml")
    # `tuner tune ... | head -1`, as a user types it: the reader takes the limits line and leaves
    shell = f"{sys.executable} -m tuner tune small.yaml -o tuned | head -1; exit ${{PIPESTATUS[0]}}"
    piped = subprocess.run(["bash", "-c", shell], cwd=tmp_path, env=ENVIRONMENT, capture_output=True, text=True)
    assert piped.returncode == 141, piped.stderr
    assert piped.stdout.startswith("limits applied:") and len(piped.stdout.splitlines()) == 1
    assert piped.stderr == "" and not (tmp_path / "tuned").exists()  # nothing written
    for arguments in (
        ("init", "template.yaml"),
        ("analyze", str(spec_copy), "--gains", str(copy / "gains.yaml")),
        ("check", str(spec_copy), str(copy)),
        ("report", str(copy), "--spec", str(spec_copy)),
        ("export", str(copy), "--allow-unverified"),
        ("--help",),
    ):
        assert _closed_pipe(*arguments, cwd=tmp_path) == 141, arguments


def test_the_init_template_is_the_cascade_and_tunes_to_met(tmp_path):
    written = run_tuner("init", "tram.yaml", cwd=tmp_path)
    assert written.returncode == 0 and written.stdout.startswith("wrote tram.yaml: "), written.stderr
    again = run_tuner("init", "tram.yaml", cwd=tmp_path)  # the message names the file, not a placeholder
    assert again.stderr == "tuner: error: tram.yaml: exists; pass --force to replace it\n"
    spec = load_spec(tmp_path / "tram.yaml")
    assert (spec.controller.structure.value, spec.controller.topology.value) == ("F-PII", "cascade")
    tuned = run_tuner("tune", "tram.yaml", cwd=tmp_path)
    assert tuned.returncode == 0, tuned.stdout[-3000:] + tuned.stderr
    assert tuned.stdout.splitlines()[-3] == "met: every spec holds"
