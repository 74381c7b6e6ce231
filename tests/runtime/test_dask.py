"""A real Dask cluster on 127.0.0.1: the same verdicts, to the bit, as local processes.

The module's fixture starts ``dask scheduler`` (free port, chosen by the scheduler and
read back from its scheduler file) and two ``dask worker --nworkers 1 --nthreads 1``
processes with this tuner on their ``PYTHONPATH`` (:func:`tuner.runtime.cluster.local_cluster`),
and stops them whatever happens, checking that none is left.
"""

from __future__ import annotations

import json

import pytest
import yaml

from tests.helpers import ROOT, T2000_GAINS, T2000_SPEC, run_tuner, write_spec_variant
from tests.helpers.small_spec import small_spec_data
from tuner.runtime.cluster import local_cluster, process_groups_alive
from tuner.spec.schema import spec_sha256

EXAMPLE = ROOT / "specs" / "route_example.yaml"
ROUTE_CURVES = 20  # the first 20 curves of specs/route_example.csv keep this under a minute


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    directory = tmp_path_factory.mktemp("dask")
    groups: set[int] = set()
    with local_cluster(directory, workers=2) as running:
        groups = {process.pid for process in running.processes}
        assert len(groups) == 3  # scheduler and two workers
        yield running
    assert process_groups_alive(groups) == []  # every dask process stopped


def _executed(address: str) -> int:
    """Tasks the cluster's workers have run so far."""
    import distributed

    with distributed.Client(address, set_as_default=False) as client:
        return sum(client.run(lambda dask_worker: dask_worker.state.executed_count).values())


@pytest.fixture(scope="module")
def short_route(tmp_path_factory):
    """The example route's first 20 curves, the grid 12 and 18 km/h, one perturbed model,
    and results/t2000's gains without their schedule (a results dir of its own)."""
    directory = tmp_path_factory.mktemp("route")
    lines = (ROOT / "specs" / "route_example.csv").read_text().splitlines()
    header = next(index for index, line in enumerate(lines) if not line.startswith("#"))
    (directory / "line.csv").write_text("\n".join(lines[header : header + 1 + ROUTE_CURVES]) + "\n")
    data = yaml.safe_load(EXAMPLE.read_text())
    data["track"]["route_file"] = "line.csv"
    data["operating"] = {"speeds_kmh": [12, 18]}
    data["robustness"] = {"tau_scale": [1.3, 1.3], "speed_scale": [1.1, 1.1], "sensor_noise_mm": 0.2, "samples": 0}
    spec = directory / "route.yaml"
    spec.write_text(yaml.safe_dump(data, sort_keys=False))
    gains = yaml.safe_load((T2000_GAINS).read_text())
    for name in ("local", "dask"):
        (directory / name).mkdir()
        record = {"gains": gains["gains"], "spec_sha256": gains["spec_sha256"], "spec_name": gains["spec_name"]}
        (directory / name / "gains.yaml").write_text(yaml.safe_dump(record))
    return spec


@pytest.mark.long
def test_route_on_dask_matches_local_processes(cluster, short_route, monkeypatch):
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)  # the local run stays local
    directory = short_route.parent
    local = run_tuner("route", str(short_route), str(directory / "local"), "--json", timeout=300)
    before = _executed(cluster.address)
    remote = run_tuner(
        "route", str(short_route), str(directory / "dask"), "--json", "--scheduler", cluster.address, timeout=300
    )
    # 120 points (below) in chunks of min(16, ceil(120 / (16 x 2 workers))) = 4: 30 tasks ran on the cluster
    assert _executed(cluster.address) - before == 30
    assert local.returncode == remote.returncode, remote.stderr
    assert local.returncode in (0, 1), local.stderr
    local_document, remote_document = json.loads(local.stdout), json.loads(remote.stdout)
    local_document.pop("gains_file"), remote_document.pop("gains_file")  # the two results dirs
    assert remote_document == local_document
    assert len(local_document["curves"]) == ROUTE_CURVES
    # 3 models (nominal, harsh, tau x1.3 speed x1.1) x 12, 18 km/h and each limit below 18
    limits = [curve["speed_limit_kmh"] for curve in local_document["curves"]]
    assert local_document["points"] == 3 * sum(len({s for s in (12.0, 18.0) if s <= v} | {v}) for v in limits)
    assert (directory / "dask" / "route.csv").read_text() == (directory / "local" / "route.csv").read_text()


def test_check_through_scheduler_and_environment(cluster, tmp_path, monkeypatch):
    """``tuner check`` of a one-point spec: the same JSON locally, with --scheduler and
    with DASK_SCHEDULER_ADDRESS."""
    data = yaml.safe_load((T2000_SPEC).read_text())
    data["track"]["curves"] = data["track"]["curves"][:1]
    data["operating"] = {"speeds_kmh": [18]}
    data["track"].pop("speed_changes")  # they run through 6-18 km/h; this spec holds 18 only
    data["robustness"] = {"tau_scale": [0.7, 1.3], "speed_scale": [1.1, 1.1], "sensor_noise_mm": 0.2, "samples": 0}
    spec = tmp_path / "one.yaml"
    spec.write_text(yaml.safe_dump(data, sort_keys=False))
    gains = yaml.safe_load((T2000_GAINS).read_text())["gains"]
    (tmp_path / "gains.yaml").write_text(yaml.safe_dump({"gains": gains, "spec_sha256": spec_sha256(spec)}))
    arguments = ("check", str(spec), str(tmp_path), "--json")
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    local = run_tuner(*arguments, timeout=300)
    before = _executed(cluster.address)
    remote = run_tuner(*arguments, "--scheduler", cluster.address, timeout=300)
    # one task: at one speed, every model's runs are simulated together (tuner.gate.gate.check_all
    # hands each worker every model at its share of the speeds, and there is one speed to share)
    assert _executed(cluster.address) - before == 1
    assert local.returncode in (0, 1), local.stderr
    assert (remote.returncode, remote.stdout) == (local.returncode, local.stdout)
    assert len(json.loads(local.stdout)["models"]) == 4  # nominal, harsh, two perturbed
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster.address)
    through_environment = run_tuner(*arguments, timeout=300)
    assert _executed(cluster.address) - before == 2
    assert (through_environment.returncode, through_environment.stdout) == (local.returncode, local.stdout)


@pytest.mark.long
def test_tune_on_dask_matches_local_processes(cluster, tmp_path, monkeypatch):
    """``tuner tune --scheduler``: the starts, their restarts (submitted while other
    starts run) and the box search run on the cluster, and gains.yaml comes out the
    same, to the bit, as on local processes (tests/helpers/small_spec.py with an uncertain tau:
    about 8 s locally)."""
    changes = {
        "solver": {"starts": 2, "workers": 2, "bound_restarts": True},
        "robustness": {"tau_scale": [0.8, 1.2], "gated_specs": ["stable", "lateral_peak", "max_sensitivity"]},
        # the filter's upper bound below where the small spec's optimum puts it (5.6 s), so a
        # verified answer sits on a bound and has a restart off it to run on the cluster
        "bounds": {key: [0.001, 1000] for key in ("kp1", "ki1", "kp2", "ki2")} | {"tau_f_s": [0.05, 1.0]},
    }
    spec = write_spec_variant(tmp_path / "small.yaml", changes, small_spec_data())
    monkeypatch.delenv("DASK_SCHEDULER_ADDRESS", raising=False)
    local = run_tuner("tune", str(spec), "-o", str(tmp_path / "local"), timeout=300)
    before = _executed(cluster.address)
    remote = run_tuner("tune", str(spec), "-o", str(tmp_path / "dask"), "--scheduler", cluster.address, timeout=300)
    assert (local.returncode, remote.returncode) == (0, 0), remote.stderr
    starts = yaml.safe_load((tmp_path / "local" / "gains.yaml").read_text())["solver"]["starts"]
    # every start and restart was one task on the cluster, and the box search at least one more
    assert _executed(cluster.address) - before > len(starts) >= 3
    assert (tmp_path / "dask" / "gains.yaml").read_text() == (tmp_path / "local" / "gains.yaml").read_text()


def test_warnings_of_tasks_come_back_the_same_from_every_executor(cluster):
    """A task's warnings travel back with its value and are raised again in the caller,
    in the items' order: ``tuner.runtime.processes.recorded_warnings`` (gains.yaml's
    ``warnings:``) sees the same entries in this process, on local processes and on
    Dask workers (whose warnings would otherwise stay in the worker's log)."""
    import warnings

    from tuner.runtime.executor import ExecutorSettings, open_executor
    from tuner.runtime.processes import recorded_warnings

    messages = ["first", "second", "first", "third"]
    found = {}
    for name, settings in (
        ("here", ExecutorSettings(workers=1, progress=False)),
        ("local", ExecutorSettings(workers=2, progress=False)),
        ("dask", ExecutorSettings(scheduler=cluster.address, progress=False)),
    ):
        with recorded_warnings() as caught, open_executor(settings) as executor:
            assert executor.map(warnings.warn, messages, chunk_size=1) == [None] * 4
        found[name] = [(w.category, w.message, w.count) for w in caught]
    assert found["here"] == [("UserWarning", "first", 2), ("UserWarning", "second", 1), ("UserWarning", "third", 1)]
    assert found["local"] == found["here"] and found["dask"] == found["here"]
