"""Benchmark of the design core: whole ``tuner`` processes, timed from outside.

For a code tree (``--tree``, default this repository) it runs, each as one process with
``PYTHONPATH`` set to the tree:

- ``tuner analyze specs/t2000.yaml``, ``--unit-runs`` times (default 3); the median wall
  time is the unit, so a tune's wall time reads in analyze units as well as seconds;
- ``tuner tune SPEC -o TMPDIR`` for each benchmark spec (``specs/t2000.yaml`` and
  the benchmark specs in ``benchmarks/specs/``; the feasibility specs only when ``--specs`` names
  them), each under ``timeout --signal=KILL`` (``--timeout``,
  default 600 s) and ``/usr/bin/time`` (wall s, user + system CPU s of the process and
  every child it waited for, peak RSS of the largest single process).

and prints one markdown table: spec, wall s, CPU s, peak RSS MiB, wall in analyze units
(the unit of the same tree), exit code, the worst lateral peak (mm, from the results
directory's ``gains.yaml``, else ``figures.json``, else the tune's output; ``-`` if
killed), the verdict, and the 1-minute load average before and after the run (the
machine may be shared: read every time against its load).

``--compare OLD_TREE`` runs both trees in one call, interleaved (new then old for every
command), so both see the same machine. The specs are read from this repository, so
both trees tune the same files.

Run (from the repository root)::

    PYTHONPATH=. python benchmarks/design_core.py --compare /path/to/old/tree
    python benchmarks/design_core.py --tree /path/to/old/tree --specs one_gain_set schedule5 --timeout 600
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

__all__ = ["FEASIBILITY", "Run", "SPECS", "analyze_unit", "main", "run_tune", "table"]

REPOSITORY = Path(__file__).resolve().parents[1]
# name -> spec file; the order of the table
SPECS = {
    "t2000": REPOSITORY / "specs" / "t2000.yaml",
    "one_gain_set": REPOSITORY / "benchmarks" / "specs" / "one_gain_set.yaml",
    "schedule5": REPOSITORY / "benchmarks" / "specs" / "schedule5.yaml",
    "lever_box": REPOSITORY / "benchmarks" / "specs" / "lever_box.yaml",
}
# the time to say "not feasible": each spec at 0.3 mm against the same spec at 8 mm (run with --specs)
FEASIBILITY = {
    f"feasibility_{kind}_{allowance}": REPOSITORY / "benchmarks" / "specs" / f"feasibility_{kind}_{allowance}.yaml"
    for kind in ("one", "schedule")
    for allowance in ("8mm", "0_3mm")
}
TIME_FORMAT = "wall=%e user=%U sys=%S maxrss_kb=%M"
KILLED = -signal.SIGKILL  # what subprocess reports for a process ended by SIGKILL
PEAK_PATTERN = re.compile(r"worst lateral\s+peak\s+([0-9.]+)\s*mm", re.IGNORECASE)


@dataclass(frozen=True)
class Run:
    """One whole process, measured.

    ``wall_s`` is the wall time (s); ``cpu_s`` user + system CPU time (s) and ``rss_mib``
    the peak resident set of the largest single process (MiB), both ``None`` when the
    process was killed (``/usr/bin/time`` dies with it). ``load`` is the 1-minute load
    average before and after.
    """

    label: str
    tree: str
    wall_s: float
    cpu_s: float | None
    rss_mib: float | None
    exit_code: int
    killed: bool
    load: tuple[float, float]
    lateral_peak_mm: float | None = None
    verdict: str = "-"


def _measured(
    command: list[str], tree: Path, timeout_s: float, log: Path
) -> tuple[float, int, dict[str, float], tuple[float, float]]:
    """Run ``command`` under ``timeout --signal=KILL`` and ``/usr/bin/time`` with the tree on
    ``PYTHONPATH``; its output goes to ``log``. Wall s (own clock), exit code, the time
    figures (empty if killed) and the load before and after."""
    environment = {**os.environ, "PYTHONPATH": str(tree)}
    # run in the log's directory: `python -m` puts the working directory first on
    # sys.path, so a checkout there would win over PYTHONPATH
    with tempfile.NamedTemporaryFile("r", suffix=".time") as figures, log.open("w") as output:
        full = ["timeout", "--signal=KILL", str(timeout_s), "/usr/bin/time", "-f", TIME_FORMAT, "-o", figures.name]
        before = os.getloadavg()[0]
        clock = time.monotonic()
        process = subprocess.Popen(
            full + command,
            env=environment,
            stdout=output,
            stderr=subprocess.STDOUT,
            start_new_session=True,
            cwd=log.parent,
        )
        code = process.wait()
        wall = time.monotonic() - clock
        with contextlib.suppress(ProcessLookupError):  # what the command left in its process group
            os.killpg(process.pid, signal.SIGKILL)
        after = os.getloadavg()[0]
        text = Path(figures.name).read_text()
    values = dict(re.findall(r"(\w+)=([0-9.]+)", text))
    return wall, code, {key: float(value) for key, value in values.items()}, (before, after)


def _tuner() -> list[str]:
    """The CLI, run by this interpreter (``PYTHONPATH`` chooses the tree's code)."""
    return [sys.executable, "-m", "tuner"]


def analyze_unit(tree: Path, runs: int, timeout_s: float, work: Path) -> list[Run]:
    """``tuner analyze specs/t2000.yaml`` of ``tree``, ``runs`` times."""
    results = []
    for index in range(runs):
        log = work / f"analyze-{_tag(tree)}-{index}.log"
        command = [*_tuner(), "analyze", str(SPECS["t2000"])]
        results.append(_run("analyze t2000", tree, command, timeout_s, log))
    return results


def _run(label: str, tree: Path, command: list[str], timeout_s: float, log: Path) -> Run:
    wall, code, figures, load = _measured(command, tree, timeout_s, log)
    killed = code in (KILLED, 128 + signal.SIGKILL) or "wall" not in figures
    return Run(
        label=label,
        tree=str(tree),
        wall_s=wall if killed else figures["wall"],
        cpu_s=None if killed else figures["user"] + figures["sys"],
        rss_mib=None if killed else figures["maxrss_kb"] / 1024,
        exit_code=code,
        killed=killed,
        load=load,
    )


def _worst_lateral(results: Path, log: Path) -> tuple[float | None, str]:
    """Worst lateral peak (mm) and verdict of a tune: its ``gains.yaml``, else its
    ``figures.json``, else the last figure its output printed."""
    gains = results / "gains.yaml"
    if gains.exists():
        data = yaml.safe_load(gains.read_text())
        peak = _find(data, "worst_lateral_peak_mm")
        if peak is None and (results / "figures.json").exists():
            peak = json.loads((results / "figures.json").read_text())["worst"]["lateral_peak_mm"]
        return peak, str(data.get("verdict", "-"))
    found = PEAK_PATTERN.findall(" ".join(log.read_text(errors="replace").split()))
    return (float(found[-1]) if found else None), "-"


def _find(data: object, key: str) -> float | None:
    """The first value under ``key`` anywhere in nested dicts and lists."""
    if isinstance(data, dict):
        if key in data:
            return float(data[key])
        data = list(data.values())
    if isinstance(data, list):
        for item in data:
            found = _find(item, key)
            if found is not None:
                return found
    return None


def run_tune(name: str, tree: Path, timeout_s: float, work: Path) -> Run:
    """``tuner tune`` of the benchmark spec ``name`` with ``tree``'s code, into a fresh directory."""
    results = work / f"{name}-{_tag(tree)}"
    shutil.rmtree(results, ignore_errors=True)
    log = work / f"{name}-{_tag(tree)}.log"
    spec = {**SPECS, **FEASIBILITY}[name]
    run = _run(f"tune {name}", tree, [*_tuner(), "tune", str(spec), "-o", str(results)], timeout_s, log)
    if run.killed:
        return run
    peak, verdict = _worst_lateral(results, log)
    return Run(**{**run.__dict__, "lateral_peak_mm": peak, "verdict": verdict})


def _tag(tree: Path) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", str(tree.resolve())).strip("_")


def _number(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def table(rows: list[Run], units: dict[str, float], timeout_s: float) -> str:
    """The markdown table of ``rows``; ``units`` is each tree's analyze median (s)."""
    lines = [
        "| spec | tree | wall s | CPU s | peak RSS MiB | wall in analyze units | exit code "
        "| worst lateral peak mm | verdict | load before/after |",
        "|---|---|---:|---:|---:|---:|---:|---:|---|---|",
    ]
    for run in rows:
        unit = units[run.tree]
        wall = f">{timeout_s:g}, killed" if run.killed else f"{run.wall_s:.1f}"
        in_units = f">{timeout_s / unit:.0f}" if run.killed else f"{run.wall_s / unit:.1f}"
        lines.append(
            f"| {run.label} | {run.tree} | {wall} | {_number(run.cpu_s, 1)} | {_number(run.rss_mib, 0)} | "
            f"{in_units} | {'KILL' if run.killed else run.exit_code} | {_number(run.lateral_peak_mm, 3)} | "
            f"{run.verdict} | {run.load[0]:.2f}/{run.load[1]:.2f} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Parse the options, run every command (trees interleaved), print the table."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tree", type=Path, default=REPOSITORY, help="code tree to measure (default: this repo)")
    parser.add_argument("--compare", type=Path, metavar="OLD_TREE", help="also run this tree, interleaved")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds before a tune is killed (600)")
    parser.add_argument(
        "--specs", nargs="+", choices=[*SPECS, *FEASIBILITY], default=list(SPECS), help="benchmark specs"
    )
    parser.add_argument("--unit-runs", type=int, default=3, help="analyze runs of the unit (median, 3)")
    parser.add_argument("--keep", type=Path, help="keep the logs and results directories here")
    options = parser.parse_args(argv)
    trees = [options.tree.resolve()] + ([options.compare.resolve()] if options.compare else [])
    work = (options.keep or Path(tempfile.mkdtemp(prefix="design-core-"))).resolve()
    work.mkdir(parents=True, exist_ok=True)
    started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
    uptime = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    units, rows = {}, []
    for index in range(options.unit_runs):  # interleaved: new, old, new, old ...
        for tree in trees:
            run = analyze_unit(tree, 1, options.timeout, work)[0]
            rows.append(run)
            print(f"analyze {index + 1}/{options.unit_runs} {tree}: {run.wall_s:.2f} s", file=sys.stderr, flush=True)
    for tree in trees:
        units[str(tree)] = statistics.median(r.wall_s for r in rows if r.tree == str(tree))
    analyze_rows = [
        min((r for r in rows if r.tree == str(tree)), key=lambda r: abs(r.wall_s - units[str(tree)])) for tree in trees
    ]
    tune_rows = []
    for name in options.specs:
        for tree in trees:
            print(f"tune {name} {tree} ...", file=sys.stderr, flush=True)
            run = run_tune(name, tree, options.timeout, work)
            tune_rows.append(run)
            print(f"  {table([run], units, options.timeout).splitlines()[-1]}", file=sys.stderr, flush=True)
    print(f"design-core benchmark, {started}; at start: {uptime}")
    print("command: " + " ".join([Path(sys.argv[0]).name, *(argv if argv is not None else sys.argv[1:])]))
    for tree in trees:
        commit = subprocess.run(
            ["git", "-C", str(tree), "log", "-1", "--format=%h %cs"], capture_output=True, text=True
        )
        print(f"tree {tree}: commit {commit.stdout.strip() or 'unknown'}")
        print(f"unit {tree}: analyze t2000, median {units[str(tree)]:.2f} s of {options.unit_runs} runs")
    print()
    print(table(analyze_rows + tune_rows, units, options.timeout))
    if not options.keep:
        shutil.rmtree(work, ignore_errors=True)
    else:
        print(f"\nlogs and results directories: {work}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
