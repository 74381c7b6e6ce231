"""Ctrl-C, SIGINT and a closed pipe end a command quietly.

Ctrl-C exits 130 with one line and no traceback or CasADi warning, ``kill -INT`` to
the main process is honoured at once, and ``tuner analyze --json | head`` ends
without a ``BrokenPipeError`` traceback. Each case here runs the real command in a
session of its own and sends it a real signal (or closes its pipe): exit 130 and the
single line ``tuner: interrupted`` (141 and nothing for the pipe), no traceback, and no
process of its session left (tuner.cli.interrupt).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tests.helpers.processes import session_members
from tests.helpers.small_spec import write_small_spec

ROOT = Path(__file__).resolve().parents[2]
_GIVE_UP_S = 60  # a command that ignores the signal fails the test instead of hanging it


def _start(*arguments: str, cwd: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "tuner", *arguments],
        cwd=cwd,
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its session id finds every descendant
    )


def _wait_for(condition, process: subprocess.Popen) -> None:
    deadline = time.monotonic() + _GIVE_UP_S
    while not condition():
        assert process.poll() is None, f"the command ended first: {process.communicate()}"
        assert time.monotonic() < deadline, "the command never reached the instant to interrupt"
        time.sleep(0.02)


def _assert_interrupted(process: subprocess.Popen) -> None:
    out, err = process.communicate(timeout=_GIVE_UP_S)
    assert process.returncode == 130, (process.returncode, err)
    assert err == "tuner: interrupted\n", err  # the one line: no traceback, no CasADi warning
    assert "Traceback" not in out
    deadline = time.monotonic() + 5.0  # the workers end with their parent (PR_SET_PDEATHSIG)
    while session_members(process.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session_members(process.pid) == [], "a process of the interrupted command survives"


@pytest.mark.parametrize("target", ["main process", "process group"])
def test_sigint_during_a_tune_stops_it_and_its_workers_with_one_line(tmp_path, target):
    # The small spec (tests/helpers/small_spec.py) with 6 starts on 2 pool processes: SIGINT once
    # both workers run IPOPT. "main process": kill -INT PID; "process group": what Ctrl-C
    # on a terminal sends, the workers receiving it too.
    spec = write_small_spec(tmp_path / "small.yaml", starts=6, workers=2, bound_restarts=True)
    process = _start("tune", str(spec), "-o", str(tmp_path / "out"), cwd=tmp_path)
    _wait_for(lambda: len(session_members(process.pid)) >= 3, process)  # the tune and its two workers
    time.sleep(0.5)  # inside their first IPOPT runs
    (os.kill if target == "main process" else os.killpg)(process.pid, signal.SIGINT)
    _assert_interrupted(process)
    assert not (tmp_path / "out").exists()  # nothing half-written: the directory is whole or absent


def test_sigint_while_the_main_process_runs_ipopt_itself(tmp_path):
    # One worker: the starts run in the main process, inside CasADi's IPOPT, which polls
    # for signals; the interrupt still ends it with the one line.
    spec = write_small_spec(tmp_path / "small.yaml", starts=2, workers=1)
    process = _start("tune", str(spec), "-o", str(tmp_path / "out"), cwd=tmp_path)
    _wait_for(lambda: process.stdout.readline().startswith("limits applied"), process)  # the spec is loaded
    time.sleep(1.0)
    os.kill(process.pid, signal.SIGINT)
    _assert_interrupted(process)


@pytest.mark.parametrize("json_flag", [["--json"], []], ids=["json", "table"])
def test_a_closed_pipe_ends_analyze_quietly(tmp_path, json_flag):
    # `tuner analyze --json | head -c 10`, made certain: the reader closes the pipe before
    # the command writes, so its first write fails with EPIPE (a document smaller than the
    # pipe's buffer would otherwise fit in it whole).
    process = _start("analyze", str(ROOT / "specs" / "t2000.yaml"), *json_flag, cwd=tmp_path)
    process.stdout.close()
    err = process.stderr.read()
    process.wait(timeout=_GIVE_UP_S)
    assert process.returncode == 141, err  # 128 + SIGPIPE, as a shell reports a pipe's end
    assert err == ""
