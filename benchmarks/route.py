"""Benchmark: the example route's check on 1 and 2 local processes and on a local Dask cluster.

Run from the repository root::

    PYTHONPATH=. python benchmarks/route.py            # the whole route (100 curves)
    PYTHONPATH=. python benchmarks/route.py --curves 20  # its first 20 curves

It checks ``results/t2000``'s gains on ``specs/route_example.yaml``'s route three
ways (in this process; a pool of 2 local processes; a Dask scheduler with 2
single-threaded workers started here on 127.0.0.1), asserts that the three verdicts
are the same bits, and measures the overhead of one task with a fan-out of no-op
tasks. From those it projects the wall time of the whole route on a 16-worker
cluster with this model (no measurement on 16 machines is made):

    T(n) = T_connect + W / n + (tasks / n) * t_task + t_chunk

``W`` is the CPU time of the 1-process run (what the runs cost on cores of their own;
on a shared machine the wall times are longer), ``t_task`` the measured Dask overhead of
one task (scheduling, pickling, the round trip), ``t_chunk`` one mean chunk (the
last chunk still running when the others are done) and ``T_connect`` the measured
time to join the scheduler. It assumes workers as fast as this machine's cores.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
import time
from pathlib import Path

from tuner.gate.route import CHUNK_POINTS, check_route, route_speeds
from tuner.gate.route_render import route_json
from tuner.results.gains import read_gains_file
from tuner.runtime.executor import ExecutorSettings, configure, default_chunk_size, open_executor
from tuner.spec.route import Route, load_route
from tuner.spec.schema import load_spec

ROOT = Path(__file__).resolve().parents[1]
SPEC = ROOT / "specs" / "route_example.yaml"
GAINS = ROOT / "results" / "t2000" / "gains.yaml"
NOOP_TASKS = 200
PROJECTED_WORKERS = 16


def _noop(chunk: list[int]) -> list[int]:
    return chunk


def _timed_route(spec, route, record, settings: ExecutorSettings) -> tuple[float, float, str]:
    """Wall time (s), this process's CPU time (s) and the JSON verdict of one route check."""
    configure(**settings.__dict__)
    start, cpu = time.perf_counter(), time.process_time()
    result = check_route(spec, route, record)
    return time.perf_counter() - start, time.process_time() - cpu, route_json(result, {})


def _load() -> str:
    return f"load average {os.getloadavg()[0]:.1f}"


def _task_overhead(settings: ExecutorSettings) -> tuple[float, float]:
    """(seconds to open the executor, seconds per no-op task) on ``settings``."""
    start = time.perf_counter()
    with open_executor(settings) as executor:
        opened = time.perf_counter() - start
        executor.map_chunks(_noop, [0, 1], 1)  # warm: the pool's processes or the workers' imports
        start = time.perf_counter()
        executor.map_chunks(_noop, list(range(NOOP_TASKS)), 1)
        return opened, (time.perf_counter() - start) / NOOP_TASKS


def _report_differences(documents: dict[str, str]) -> None:
    """Print every curve field that differs between the runs (they should not)."""
    parsed = {name: json.loads(text) for name, text in documents.items()}
    first_name, first = next(iter(parsed.items()))
    for name, document in parsed.items():
        for mine, theirs in zip(first["curves"], document["curves"], strict=True):
            for key, value in mine.items():
                if theirs[key] != value:
                    print(f"DIFFERENT {first_name} vs {name}: {mine['name']} {key}: {value!r} != {theirs[key]!r}")


def main() -> None:
    """Run the three configurations and print the table and the projection."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--curves", type=int, default=None, help="check only the route's first N curves")
    parser.add_argument("--json", type=Path, default=None, help="also write the numbers to this file")
    arguments = parser.parse_args()

    from tuner.runtime.cluster import local_cluster

    spec = load_spec(SPEC)
    full = load_route(spec, SPEC)
    route = Route(full.path, full.curves[: arguments.curves] if arguments.curves else full.curves)
    record = read_gains_file(GAINS, spec.controller.structure)
    models = 2 + (len(spec.robustness.tau_scale) * len(spec.robustness.speed_scale) if spec.robustness else 0)

    def points(curves) -> int:
        return models * sum(len(route_speeds(spec, record, curve.speed_limit_kmh)) for curve in curves)

    runs = points(route.curves)
    print(f"route: {len(route.curves)} of {len(full.curves)} curves, {runs} simulated runs ({models} models)")
    timings: dict[str, float] = {}
    documents: dict[str, str] = {}
    loads: dict[str, str] = {}
    for name, settings in (
        ("local, 1 process", ExecutorSettings(workers=1, progress=False)),
        ("local, 2 processes", ExecutorSettings(workers=2, progress=False)),
    ):
        before = _load()
        timings[name], cpu, documents[name] = _timed_route(spec, route, record, settings)
        loads[name] = f"{before} -> {_load()}"
        if settings.workers == 1:
            one_cpu = cpu
        print(f"{name}: {timings[name]:.1f} s ({loads[name]})")
    local_open, local_task = _task_overhead(ExecutorSettings(workers=2, progress=False))
    with tempfile.TemporaryDirectory(prefix="tuner-bench-") as scratch:
        start = time.perf_counter()
        with local_cluster(Path(scratch)) as cluster:
            cluster_start = time.perf_counter() - start
            dask = ExecutorSettings(scheduler=cluster.address, progress=False)
            name = "Dask, scheduler + 2 workers"
            before = _load()
            timings[name], _, documents[name] = _timed_route(spec, route, record, dask)
            loads[name] = f"{before} -> {_load()}"
            print(
                f"{name}: {timings[name]:.1f} s ({loads[name]}; cluster started in {cluster_start:.1f} s, not counted)"
            )
            dask_open, dask_task = _task_overhead(dask)
    identical = len(set(documents.values())) == 1
    if not identical:
        _report_differences(documents)

    one = timings["local, 1 process"]
    tasks = math.ceil(runs / min(CHUNK_POINTS, default_chunk_size(runs, 1)))  # of the 1-process run
    per_run = one_cpu / runs  # CPU time: what a run costs on a core of its own
    per_chunk = one_cpu / tasks
    full_runs = points(full.curves)
    work_full = per_run * full_runs
    tasks_full = math.ceil(full_runs / CHUNK_POINTS)
    projected = dask_open + work_full / PROJECTED_WORKERS + tasks_full / PROJECTED_WORKERS * dask_task + per_chunk
    numbers = {
        "curves": len(route.curves),
        "runs": runs,
        "tasks": tasks,
        "seconds": timings,
        "load": loads,
        "cpu_seconds_1_process": one_cpu,
        "speedup_2_local": one / timings["local, 2 processes"],
        "speedup_2_dask": one / timings["Dask, scheduler + 2 workers"],
        "seconds_per_run": per_run,
        "seconds_per_task": per_chunk,
        "local_pool_open_s": local_open,
        "local_overhead_per_task_s": local_task,
        "dask_connect_s": dask_open,
        "dask_overhead_per_task_s": dask_task,
        "dask_cluster_start_s": cluster_start,
        "identical": identical,
        "full_route_runs": full_runs,
        "full_route_projected_1_worker_s": work_full,
        "full_route_projected_16_workers_s": projected,
    }
    print(
        f"speed-up on 2: local x{numbers['speedup_2_local']:.2f}, Dask x{numbers['speedup_2_dask']:.2f}; "
        f"results identical: {identical}"
    )
    print(
        f"per run {per_run * 1e3:.0f} ms of CPU ({one_cpu:.1f} s CPU in {one:.1f} s wall on 1 process), "
        f"per task of {CHUNK_POINTS} runs {per_chunk:.2f} s; overhead per task: "
        f"local pool {local_task * 1e3:.1f} ms, Dask {dask_task * 1e3:.1f} ms; Dask connect {dask_open:.2f} s"
    )
    print(
        f"whole route ({full_runs} runs, {tasks_full} tasks): 1 worker {work_full:.0f} s; projected on "
        f"{PROJECTED_WORKERS} Dask workers {projected:.0f} s (x{work_full / projected:.1f})"
    )
    if arguments.json is not None:
        arguments.json.write_text(json.dumps(numbers, indent=2) + "\n")


if __name__ == "__main__":
    main()
