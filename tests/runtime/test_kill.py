"""SIGKILL at many instants of ``tune`` and ``export`` never loses or mixes a results directory.

A kill at any instant leaves either the previous DIR or the new one, never
neither and never a mixture; stray staging directories are cleaned up by the next
run to that target; workers end when their parent dies. Each kill here is checked
for all three: the directory is byte-identical to the previous one or wholly the new
one, no process of the killed command's session survives, and what it left beside
the directory belongs to dead processes and is gone after the next complete run.

The instants are spread evenly from 0.1 s to the length of an unkilled run (import,
convex design, IPOPT in the pool workers, sensitivities, writing), one kill of
``tune`` the moment its pool workers exist, and four kills
inside the write phase (a few milliseconds long): the command runs under a wrapper
that stops itself at a step (staging directory made, second file written, just
before and just after the swap) and is killed while stopped.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tests.helpers import record_passed_check
from tests.helpers.processes import session_members
from tests.helpers.small_spec import write_small_spec
from tuner.core.atomic import clean_stale, leftovers

ROOT = Path(__file__).resolve().parents[2]
_SPREAD = {"tune": 3}  # evenly spread instants of a tune (the write phase is hit on purpose below)
# The write phase lasts milliseconds, too short to hit with a timer: the command is
# run under a wrapper that stops it (SIGSTOP) at each of these steps, then killed.
_WRITE_PHASE = ("staging made", "file 2 written", "before the swap", "after the swap")
_PAUSING = """
import os, pathlib, signal, sys
import tuner.core.atomic as atomic
from tuner.cli.app import main
pause = os.environ["TUNER_TEST_PAUSE"]
written = 0

def stop(step):
    if step == pause:
        os.kill(os.getpid(), signal.SIGSTOP)

def writer(original):
    def write(self, *arguments, **options):
        global written
        if ".staging." in self.parent.name:
            stop("staging made") if written == 0 else None
            result = original(self, *arguments, **options)
            written += 1
            stop(f"file {written} written")
            return result
        return original(self, *arguments, **options)
    return write

pathlib.Path.write_text = writer(pathlib.Path.write_text)
pathlib.Path.write_bytes = writer(pathlib.Path.write_bytes)
exchange = atomic._exchange

def pausing_exchange(first, second):
    stop("before the swap")
    swapped = exchange(first, second)
    stop("after the swap")
    return swapped

atomic._exchange = pausing_exchange
sys.exit(main(sys.argv[1:]))
"""
_VOLATILE = ("time_s",)  # gains.yaml's solver record: wall-clock time of the solve
# files that record the solve's wall-clock time (main's run.json, and the report page's
# "solver time" row): compared by presence only
_TIMED_FILES = ("run.json", "report/index.html")


def _start(*arguments: str, pause: str | None = None, wrapper: str | None = None) -> subprocess.Popen:
    """``tuner ARGUMENTS`` in a session of its own; with ``pause``, under ``wrapper``
    (:data:`_PAUSING` by default), which stops itself at that step."""
    command = ["-m", "tuner"] if pause is None else ["-c", wrapper or _PAUSING]
    return subprocess.Popen(
        [sys.executable, *command, *arguments],
        env=dict(os.environ, PYTHONPATH=str(ROOT), TUNER_TEST_PAUSE=pause or ""),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,  # its session id finds every descendant, re-parented or not
    )


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


def _assert_session_ends(session: int) -> None:
    deadline = time.monotonic() + 5.0  # PR_SET_PDEATHSIG is immediate; the watchdog polls every 0.2 s
    while session_members(session) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert session_members(session) == [], f"processes of killed session {session} survive"


def _snapshot(directory: Path) -> dict[str, bytes] | None:
    if not directory.exists():
        return None
    return {str(path.relative_to(directory)): path.read_bytes() for path in directory.rglob("*") if path.is_file()}


def _comparable(files: dict[str, bytes]) -> dict[str, object]:
    """Files with gains.yaml parsed and its wall-clock times dropped."""
    result: dict[str, object] = {name: (None if name in _TIMED_FILES else data) for name, data in files.items()}
    if "gains.yaml" in files:
        document = yaml.safe_load(files["gains.yaml"])
        for key in _VOLATILE:
            document.get("solver", {}).pop(key, None)
        result["gains.yaml"] = document
    return result


def _restore(directory: Path, files: dict[str, bytes]) -> None:
    """Put ``files`` back as the directory's whole content (between kills)."""
    if _snapshot(directory) == files:
        return
    for path in sorted(directory.rglob("*"), reverse=True):
        path.rmdir() if path.is_dir() else path.unlink()
    for name, data in files.items():
        (directory / name).parent.mkdir(parents=True, exist_ok=True)
        (directory / name).write_bytes(data)


def _kill_when_stopped(process: subprocess.Popen) -> None:
    while process.poll() is None:
        try:
            if Path(f"/proc/{process.pid}/stat").read_text().rpartition(")")[2].split()[0] == "T":
                os.kill(process.pid, signal.SIGKILL)
                return
        except OSError:
            pass
        time.sleep(0.005)


def _kill_with_workers(process: subprocess.Popen) -> int:
    """Kill as soon as the session has pool workers (IPOPT running); returns its size then."""
    while process.poll() is None:
        members = len(session_members(process.pid))
        if members > 1:
            os.kill(process.pid, signal.SIGKILL)
            return members
        time.sleep(0.01)
    return 0


def _kill_at(process: subprocess.Popen, instant_s: float) -> int:
    """Kill at ``instant_s`` after the start; returns how many processes the session had then."""
    try:
        process.wait(timeout=instant_s)
    except subprocess.TimeoutExpired:
        members = len(session_members(process.pid))
        os.kill(process.pid, signal.SIGKILL)
        return members
    return 0


def _kill_everywhere(arguments: list[str], target: Path, previous: dict, new: dict, length_s: float) -> list[str]:
    """Kill ``tuner ARGUMENTS`` at every instant; returns the outcome of each kill."""
    count = _SPREAD[arguments[0]]
    plans: list[float | str] = [0.1 + (length_s - 0.1) * k / (count - 1) for k in range(count)]
    plans += (["children running"] if arguments[0] == "tune" else []) + list(_WRITE_PHASE)
    outcomes = []
    for plan in plans:
        _restore(target, previous)
        if isinstance(plan, float):
            process = _start(*arguments)
            members = _kill_at(process, plan)
            when = f"at {plan:.3g} s" + (f" ({members - 1} children running)" if members > 1 else "")
        elif plan == "children running":
            process = _start(*arguments)
            members = _kill_with_workers(process)
            assert members > 1, "the tune ended before its pool started"
            when = f"while {members - 1} child process(es) ran"
        else:
            process = _start(*arguments, pause=plan)
            _kill_when_stopped(process)
            when = plan
        process.wait()
        _assert_session_ends(process.pid)
        found = _snapshot(target)
        assert found is not None, f"kill {when}: {target} is gone"
        if found == previous:
            outcome = "previous"
        else:
            assert _comparable(found) == _comparable(new), f"kill {when}: a mixture of runs in {target}"
            outcome = "new"
        for path in leftovers(target):  # only what killed runs left: each names a dead process
            assert not _alive(int(path.name.split(".")[-2])), path
        outcomes.append(f"{arguments[0]} killed {when}: {outcome} directory (exit {process.returncode})")
    return outcomes


def _run(*arguments: str) -> float:
    clock = time.monotonic()
    completed = subprocess.run(
        [sys.executable, "-m", "tuner", *arguments],
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert completed.returncode == 0, completed.stderr
    return time.monotonic() - clock


@pytest.mark.long
def test_kills_of_tune_leave_the_previous_or_the_new_directory(tmp_path):
    # two workers and two starts: the pool's children exist while IPOPT runs
    spec = write_small_spec(tmp_path / "small.yaml", workers=2, starts=2)
    target = tmp_path / "results" / "small"
    tune_s = _run("tune", str(spec), "-o", str(target))
    tuned = _snapshot(target)  # what a tune writes: no check record, no export
    record_passed_check(target)  # the export takes the gains
    _run("export", str(target))
    exported = _snapshot(target)
    assert set(exported) - set(tuned) == {"check.json", "schedule.json", "schedule.csv", "schedule.h", "schedule.st"}

    # tune over an exported directory: the new one holds no export, the old one does
    outcomes = _kill_everywhere(["tune", str(spec), "-o", str(target)], target, exported, tuned, tune_s)
    print("\n".join(outcomes))
    assert "child process(es) ran: previous" in outcomes[_SPREAD["tune"]]
    assert len(outcomes) == _SPREAD["tune"] + 1 + len(_WRITE_PHASE)
    # the write phase really was interrupted: killed (-9), before the swap the old directory, after it the new
    staged = outcomes[_SPREAD["tune"] + 1 :]
    assert all(line.endswith("(exit -9)") for line in staged), staged
    assert [("previous" in line) for line in staged] == [True, True, True, False], staged

    # the next complete run to the target cleans every stray staging directory
    _restore(target, exported)
    _run("tune", str(spec), "-o", str(target))
    assert leftovers(target) == []
    assert _comparable(_snapshot(target)) == _comparable(tuned)
    assert clean_stale(target) == []


# export writes inside DIR (tuner.core.atomic.update_directory: DIR is never replaced, so a
# read-only DIR refuses): every file whole to a temporary, then one rename each. A kill
# leaves each file whole, old or new; the renames are stopped at on purpose, as above.
_EXPORT_PHASE = ("before the renames", "between renames")
_PAUSING_RENAMES = """
import os, signal, sys
pause = os.environ["TUNER_TEST_PAUSE"]
renamed = 0
replace = os.replace

def pausing_replace(source, target):
    global renamed
    if str(source).endswith(".tmp"):
        if renamed == 0 and pause == "before the renames":
            os.kill(os.getpid(), signal.SIGSTOP)
        replace(source, target)
        renamed += 1
        if renamed == 1 and pause == "between renames":
            os.kill(os.getpid(), signal.SIGSTOP)
        return
    replace(source, target)

os.replace = pausing_replace
from tuner.cli.app import main
sys.exit(main(sys.argv[1:]))
"""


def test_kills_of_export_leave_every_file_whole_and_the_next_export_completes(tmp_path, small_tuned):
    assert small_tuned.returncode == 0, small_tuned.stderr
    target = tmp_path / "out"  # the small spec tuned (conftest: small_tuned)
    record_passed_check(target)  # the export takes the gains
    tuned = _snapshot(target)
    export_s = _run("export", str(target))
    exported = _snapshot(target)
    plans: list[float | str] = [0.1 + (export_s - 0.1) * k / 3 for k in range(4)] + list(_EXPORT_PHASE)
    outcomes = []
    for plan in plans:
        _restore(target, tuned)
        if isinstance(plan, float):
            process = _start("export", str(target))
            _kill_at(process, plan)
        else:
            process = _start("export", str(target), pause=plan, wrapper=_PAUSING_RENAMES)
            _kill_when_stopped(process)
        process.wait()
        _assert_session_ends(process.pid)
        found = _snapshot(target)
        assert found is not None, f"kill {plan}: {target} is gone"
        stray = [name for name in found if name.endswith(".tmp")]
        whole = {name: data for name, data in found.items() if name not in stray}
        for name, data in whole.items():  # each file whole: the tuned one, or the exported one
            assert data == exported[name] or data == tuned.get(name), f"kill {plan}: {name} is neither"
        added = sorted(set(whole) - set(tuned))
        outcomes.append((plan, process.returncode, len(added)))
    for plan, code, count in outcomes:
        print(f"export killed {plan}: {count} of 4 files renamed (exit {code})")
    # the renames really were interrupted: none done before them, one done between them
    assert [(code, count) for _plan, code, count in outcomes[-2:]] == [(-9, 0), (-9, 1)], outcomes
    # the next complete export removes the killed runs' temporaries and writes every file
    _run("export", str(target))
    assert _snapshot(target) == exported


_POOL_PARENT = """
import os, sys, time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from tuner.runtime.processes import end_with_parent

def sleeper(seconds):
    time.sleep(seconds)

initializer = end_with_parent if sys.argv[1] == "armed" else None
with ProcessPoolExecutor(2, mp_context=get_context("fork"), initializer=initializer) as pool:
    futures = [pool.submit(sleeper, 60) for _ in range(2)]
    time.sleep(0.5)
    print(" ".join(str(pid) for pid in pool._processes), flush=True)
    time.sleep(60)
"""


def _pool_workers_after_parent_killed(mode: str) -> list[int]:
    parent = subprocess.Popen(
        [sys.executable, "-c", _POOL_PARENT, mode],
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    workers = [int(pid) for pid in parent.stdout.readline().split()]
    assert len(workers) == 2
    os.kill(parent.pid, signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 3.0
    while any(_alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.05)
    survivors = [pid for pid in workers if _alive(pid)]
    for pid in survivors:
        os.kill(pid, signal.SIGKILL)
    return survivors


def test_pool_workers_end_when_their_parent_is_killed():
    assert _pool_workers_after_parent_killed("armed") == []
    # without the initializer they outlive it (orphans), so the test can fail
    assert len(_pool_workers_after_parent_killed("plain")) == 2
