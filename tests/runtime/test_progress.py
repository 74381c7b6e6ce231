"""Progress (issues 13 and 24): on a terminal every fan-out longer than a second shows a
bar with its ETA, under the tune's status line, which names the stage (k of n) and the
time elapsed against the time budget; off a terminal no bar is drawn and the tune prints
one line per stage instead, so that a CI log is not silent for minutes."""

from __future__ import annotations

import hashlib
import json
import os
import pty
import re
import select
import subprocess
import sys
import time

import pytest
import yaml

from tests.helpers import ROOT, run_tuner
from tests.helpers.small_spec import write_small_spec
from tuner.runtime.display import StagePlan, progress_line

_TIMEOUT_S = 300  # a hung tune fails the test instead of hanging the suite


def _on_a_terminal(*arguments: str) -> tuple[int, str]:
    """``python -m tuner ARGUMENTS`` with stdout and stderr on a pseudo-terminal."""
    master, slave = pty.openpty()
    environment = dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS="120", TERM="xterm")
    process = subprocess.Popen(
        [sys.executable, "-m", "tuner", *arguments], stdin=slave, stdout=slave, stderr=slave, env=environment
    )
    os.close(slave)
    chunks, deadline = [], time.monotonic() + _TIMEOUT_S
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 1.0)
            if not ready:
                if process.poll() is not None:
                    break
                continue
            try:
                data = os.read(master, 65536)
            except OSError:  # the terminal closed with the process
                break
            if not data:
                break
            chunks.append(data)
        else:
            raise AssertionError(f"tuner {' '.join(arguments)} still running after {_TIMEOUT_S} s")
    finally:
        if process.poll() is None:
            process.kill()
        os.close(master)
    return process.wait(timeout=60), b"".join(chunks).decode(errors="replace")


@pytest.mark.long
def test_a_tune_shows_its_fan_outs_with_their_eta_on_a_terminal_only(tmp_path):
    # The small spec (tests/helpers/small_spec.py) with 6 starts on two processes and their
    # restarts: each start is a few IPOPT runs of a second or more, so the starts'
    # fan-out lasts several seconds, well past the bar's 1 s threshold, and its bar is drawn.
    spec = write_small_spec(tmp_path / "small.yaml", starts=6, workers=2, bound_restarts=True)
    code, screen = _on_a_terminal("tune", str(spec), "-o", str(tmp_path / "terminal"))
    assert code == 0, screen
    screen = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", screen)  # the terminal's colours and cursor moves
    # the bar of the starts: its name, done of total (the total grows as restarts join), the ETA
    assert re.search(r"starts\s.*\b\d+/\d+\b.*ETA", screen), screen[-2000:]
    # the status line above it: the stage of tuner.api.tune_stages (the small spec: the one
    # gain set, the gate's models, the verdict, the sensitivities, the report), the time
    # against solver.time_limit_s's default of 300 s, and the design's message
    assert re.search(r"stage 1 of 5 \(the one gain set\), \d:\d\d of the 5:00 budget: 6 starts", screen), screen[-2000:]
    piped = run_tuner("tune", str(spec), "-o", str(tmp_path / "piped"))
    assert piped.returncode == 0, piped.stderr
    assert "ETA" not in piped.stdout + piped.stderr
    stages = re.findall(r"^stage (\d) of (\d) \(([^)]*)\), \d:\d\d of the 5:00 budget$", piped.stdout, re.MULTILINE)
    assert stages == [
        ("1", "5", "the one gain set"),
        ("2", "5", "the gate's models"),
        ("3", "5", "the verdict"),
        ("4", "5", "the sensitivities"),
        ("5", "5", "the report"),
    ], piped.stdout


def test_stage_plan_counts_k_of_n_and_never_goes_back():
    # tuner.runtime.display.StagePlan: t2000's plan (tuner.api.tune_stages: a schedule
    # with a worst-case box), entered as tuner.design.pipeline runs it when the refined
    # schedule needs the box search again.
    plan = StagePlan(
        [
            "the breakpoints alone",
            "the schedule",
            "the box search",
            "the schedule's verification",
            "the verdict",
            ("the sensitivities", "the diagnosis"),
            "the report",
        ]
    )
    seen = []
    for name in (
        "the breakpoints alone",
        "the schedule",
        "the box search",
        "the schedule's verification",
        "the box search",  # again, on the refined schedule: one stage more
        "the schedule's verification",  # and its verification again
        "the verdict",
        "the diagnosis",  # the other name of the sensitivities' slot
        "the report",
    ):
        assert plan.enter(name)
        seen.append((plan.number, plan.total))
    assert seen == [(1, 7), (2, 7), (3, 7), (4, 7), (5, 8), (6, 9), (7, 9), (8, 9), (9, 9)]
    assert not plan.enter("the report")  # the stage running already: no new line
    skipping = StagePlan(["the one gain set", "the verdict", ("the sensitivities", "the diagnosis"), "the report"])
    skipping.enter("the one gain set")
    skipping.enter("the report")  # neither sensitivities nor diagnosis (a verdict of robust stability)
    assert (skipping.number, skipping.total) == (2, 2)


def test_progress_line_names_the_stage_and_the_budget():
    plan = StagePlan(["the one gain set", "the report"])
    assert progress_line(plan, 5.2, 300.0) == "0:05 of the 5:00 budget"  # no stage entered yet
    plan.enter("the one gain set")
    assert progress_line(plan, 3725.0, 7200.0) == "stage 1 of 2 (the one gain set), 1:02:05 of the 2:00:00 budget"
    assert progress_line(None, 61.0, None) == "1:01"


def test_check_prints_one_line_per_stage_off_a_terminal_and_none_in_json(tmp_path):
    # `tuner check` of t2000 takes minutes on a loaded machine, and a CI log must not
    # stay silent until its report. Off a terminal it prints a line per stage (the small spec has no
    # robustness section: the models and the findings, no certificate); --json keeps
    # stdout one JSON document. The paper's eq. 20 gains, recorded as the small spec's.
    spec = write_small_spec(tmp_path / "small.yaml")
    directory = tmp_path / "results"
    directory.mkdir()
    record = {
        "gains": {"kp1": 0.38, "ki1": 0.15873, "kp2": 0.5, "ki2": 7.0, "tau_f_s": 3.0},
        "spec_sha256": hashlib.sha256(spec.read_bytes()).hexdigest(),
        "spec_name": "small",
    }
    (directory / "gains.yaml").write_text(yaml.safe_dump(record), encoding="utf-8")
    checked = run_tuner("check", str(spec), str(directory))
    assert checked.returncode in (0, 1), checked.stderr
    stages = re.findall(r"^stage (\d) of (\d) \(([^)]*)\), \d:\d\d$", checked.stdout, re.MULTILINE)
    assert stages == [("1", "2", "the models"), ("2", "2", "the findings")], checked.stdout
    as_json = run_tuner("check", str(spec), str(directory), "--json")
    assert "models" in json.loads(as_json.stdout)  # nothing but the document
