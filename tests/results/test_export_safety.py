"""Export only what was verified, all or nothing, honouring the umask; check finds stale exports.

Issues 11 and 15. The gains files are synthetic (``write_gains`` of test_export.py,
the fields ``tuner tune`` writes); CLI behaviour runs the real command in a subprocess.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest
import yaml

from tests.helpers import ROOT, SPEC_PATH, record_passed_check, run_tuner
from tests.helpers.gains_files import OUTPUTS, write_gains
from tuner.cli.export import run_export
from tuner.core.atomic import stage_directory, write_atomic
from tuner.core.errors import TunerError
from tuner.results.export import export_problems
from tuner.spec.schema import Structure, spec_sha256


def set_verdict(directory: Path, changes: dict) -> None:
    """Replace the ``verdict`` of a synthetic ``gains.yaml`` by ``changes`` (none when empty)."""
    path = directory / "gains.yaml"
    document = yaml.safe_load(path.read_text(encoding="utf-8"))
    document.pop("verdict")
    document.update(changes)
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(directory)  # the gate passed them: the verdict alone decides


@pytest.mark.parametrize(
    ("changes", "named"),
    [
        ({"verdict": "not_met", "verdict_reasons": ["unstable at tau x0.7"]}, "not met (unstable at tau x0.7)"),
        ({"verdict": {"status": "not met", "reasons": ["Ms 2.4"]}}, "not met (Ms 2.4)"),
        ({"solver": {"status": "infeasible"}}, "not met (solver status infeasible)"),
        ({}, "not met (no status recorded)"),
    ],
)
def test_unverified_gains_are_refused_then_exported_with_their_verdict(tmp_path, changes, named) -> None:
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    set_verdict(directory, changes)
    refused = run_tuner("export", str(directory))
    assert refused.returncode == 1
    # the message spells the verdict as gains.yaml does; the files write the value "not met"
    assert named.replace("not met", "verdict not_met") in refused.stderr and "--allow-unverified" in refused.stderr
    assert not any((directory / name).exists() for name in OUTPUTS)

    allowed = run_tuner("export", str(directory), "--allow-unverified")
    assert allowed.returncode == 0, allowed.stderr
    for name in ("schedule.h", "schedule.st"):
        text = (directory / name).read_text(encoding="utf-8")
        assert f"verdict: {named}\n" in text and "NOT VERIFIED: exported with --allow-unverified" in text, name
    document = json.loads((directory / "schedule.json").read_text(encoding="utf-8"))
    assert (document["verdict"], document["verified"]) == ("not met", False)
    assert named.startswith("not met (") and "; ".join(document["verdict_reasons"]) == named[len("not met (") : -1]
    # the CSV is the table alone: its first line is the header
    assert (directory / "schedule.csv").read_text(encoding="utf-8").startswith("speed_kmh,")
    assert "#define TUNER_VERIFIED 0 " in (directory / "schedule.h").read_text(encoding="utf-8")


def test_legacy_optimal_gains_without_a_verdict_are_exported(tmp_path) -> None:
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    set_verdict(directory, {"solver": {"status": "optimal"}})
    assert run_export(directory, "json") == 0
    assert '"verified": true' in (directory / "schedule.json").read_text(encoding="utf-8")


def test_a_directory_in_the_way_leaves_nothing_half_written(tmp_path) -> None:
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    (directory / "schedule.csv").mkdir()
    result = run_tuner("export", str(directory))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "schedule.csv" in result.stderr
    assert not (directory / "schedule.json").exists()
    assert sorted(path.name for path in directory.iterdir()) == ["check.json", "gains.yaml", "schedule.csv"]


def test_a_failing_write_leaves_the_previous_files(tmp_path, monkeypatch) -> None:
    # export writes every file to a temporary one inside DIR before renaming any
    # (tuner.core.atomic.update_directory): a write that fails midway leaves the
    # previous export whole
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    assert run_export(directory, "json,csv,c,st") == 0
    before = {name: (directory / name).read_bytes() for name in OUTPUTS}
    document = yaml.safe_load((directory / "gains.yaml").read_text(encoding="utf-8"))
    document["gains"]["kp1"] = 9.5  # new gains: every file would change
    document["schedule"][0]["kp1"] = 9.5
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(directory)
    writes = []
    real_write = Path.write_bytes

    def failing_third(path, data):
        writes.append(path.name)
        if len(writes) == 3:
            raise OSError(28, "No space left on device")
        return real_write(path, data)

    monkeypatch.setattr(Path, "write_bytes", failing_third)
    with pytest.raises(TunerError, match=r"cannot write"):
        run_export(directory, "json,csv,c,st")
    monkeypatch.undo()
    assert {name: (directory / name).read_bytes() for name in OUTPUTS} == before
    assert sorted(path.name for path in directory.iterdir()) == sorted(["check.json", "gains.yaml", *OUTPUTS])
    assert [path.name for path in directory.parent.iterdir()] == ["results"]  # no staging left beside it


NOBODY = 65534  # uid and gid of nobody / nogroup
# Root ignores permissions, so as root the export runs as nobody. The interpreter lives
# where nobody may not read (root's pyenv), so the process starts as root, imports what
# export needs, then drops to nobody before it runs the command.
_AS_NOBODY = f"""
import os, sys
import tuner.cli, tuner.cli.export
os.setgroups([]); os.setgid({NOBODY}); os.setuid({NOBODY})
sys.exit(tuner.cli.main(sys.argv[1:]))
"""


def _unprivileged(*arguments: str) -> subprocess.CompletedProcess[str]:
    """``tuner ARGUMENTS`` as an unprivileged user: nobody when this is root, else this user."""
    if os.geteuid() != 0:
        return run_tuner(*arguments)
    environment = dict(os.environ, PYTHONPATH=str(ROOT))
    command = [sys.executable, "-c", _AS_NOBODY, *arguments]
    return subprocess.run(command, env=environment, capture_output=True, text=True, timeout=300, cwd="/")


def _can_drop_to_nobody() -> bool:
    drop = f"import os; os.setgroups([]); os.setgid({NOBODY}); os.setuid({NOBODY})"
    return subprocess.run([sys.executable, "-c", drop], capture_output=True).returncode == 0


def _state(parent: Path) -> dict[str, object]:
    """Every path under ``parent``: its inode, mode, owner and bytes (a file's)."""
    return {
        str(path.relative_to(parent)): (
            path.stat().st_ino,
            path.stat().st_mode,
            path.stat().st_uid,
            path.read_bytes() if path.is_file() else None,
        )
        for path in [parent, *parent.rglob("*")]
    }


@pytest.mark.skipif(
    os.geteuid() == 0 and not _can_drop_to_nobody(), reason="root, and cannot switch to uid 65534 to honour permissions"
)
def test_a_read_only_directory_is_exit_2_with_nothing_written() -> None:
    # export into DIR of mode 555 (an unprivileged user, a writable parent) must neither
    # swap in a new directory nor leave the old one beside it as .DIR.staging.*
    parent = Path(tempfile.mkdtemp(prefix="tuner-read-only-"))  # not under root's 0700 pytest directory
    try:
        parent.chmod(0o777)  # writable by nobody: only DIR's own mode may refuse
        directory = write_gains(parent / "results", Structure.F_PII)
        assert run_export(directory, "json,csv") == 0  # an earlier export, which must stay as it is
        directory.chmod(0o555)
        before = _state(parent)
        result = _unprivileged("export", str(directory), "--format", "json,csv,c,st")
        assert result.returncode == 2, result
        assert len(result.stderr.splitlines()) == 1 and result.stderr.startswith("tuner: error: ")
        assert str(directory) in result.stderr and "nothing written" in result.stderr
        assert _state(parent) == before  # no new file, no staging, the same directory, every byte
    finally:
        (parent / "results").chmod(0o755)
        shutil.rmtree(parent)


@pytest.mark.parametrize(("umask", "file_mode", "directory_mode"), [(0o022, 0o644, 0o755), (0o077, 0o600, 0o700)])
def test_written_files_and_directories_honour_the_umask(tmp_path, umask, file_mode, directory_mode) -> None:
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    exported = subprocess.run(
        [sys.executable, "-m", "tuner", "export", str(directory)],
        env=dict(os.environ, PYTHONPATH=str(ROOT)),
        preexec_fn=lambda: os.umask(umask),
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert exported.returncode == 0, exported.stderr
    for name in OUTPUTS:
        assert stat.S_IMODE((directory / name).stat().st_mode) == file_mode, name
    previous = os.umask(umask)
    try:
        with stage_directory(tmp_path / "fresh") as staging:
            (staging / "gains.yaml").write_text("gains: {}\n", encoding="utf-8")
            record_passed_check(staging)
        write_atomic(tmp_path / "fresh" / "more.txt", "x\n")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "fresh").stat().st_mode) == directory_mode
    assert stat.S_IMODE((tmp_path / "fresh" / "gains.yaml").stat().st_mode) == file_mode
    assert stat.S_IMODE((tmp_path / "fresh" / "more.txt").stat().st_mode) == file_mode


def test_export_problems_find_stale_and_edited_exports(tmp_path) -> None:
    directory = write_gains(tmp_path / "results", Structure.F_PII)
    assert run_export(directory, "json,csv,c,st") == 0
    assert export_problems(directory) == []
    header = directory / "schedule.h"
    header.write_text(header.read_text(encoding="utf-8").replace("TUNER_SCHEDULE_POINTS 4", "TUNER_SCHEDULE_POINTS 3"))
    assert export_problems(directory) == [
        f"{header}: differs from what tuner export writes from {directory / 'gains.yaml'}; re-run tuner export"
    ]
    gains = directory / "gains.yaml"
    gains.write_text(gains.read_text(encoding="utf-8").replace("kp1: 0.3333333333333333", "kp1: 0.34"))
    problems = export_problems(directory)
    stale = [line for line in problems if "made from a gains.yaml of sha256" in line]
    assert len(stale) == 3 and len(problems) == 4  # json, h, st name their gains.yaml ...
    # ... the CSV, the table alone, is judged by its text: the changed kp1 is in it
    assert problems[1] == (
        f"{directory / 'schedule.csv'}: differs from what tuner export writes from {gains}; re-run tuner export"
    )
    record_passed_check(directory)  # the new gains checked: export takes them
    assert run_export(directory, "json,csv,c,st") == 0
    assert export_problems(directory) == []


def test_check_fails_naming_a_stale_export(tmp_path) -> None:
    # a small spec (one speed, one curve, fixed gains) keeps the independent check short
    spec_path = tmp_path / "small.yaml"
    text = SPEC_PATH.read_text(encoding="utf-8")
    text = text.replace("speeds_kmh: [6, 12, 18]\n  schedule_step_kmh: 2", "speeds_kmh: [6]")
    text = text.replace("    - {radius_m: 50, angle_deg: 20}\n    - {radius_m: 129, angle_deg: 11}\n", "")
    text = text.split("\nrobustness:")[0] + "\n"  # the nominal and harsh models only
    text = text.replace("topology: cascade", "topology: series")  # write_gains records a series controller
    text = re.sub(r"^  bandwidth_ratio: .*\n", "", text, flags=re.MULTILINE)  # series has one loop: no ratio
    text = re.sub(r"^  speed_changes:\n(?:    .*\n)*", "", text, flags=re.MULTILINE)  # they run 6-18 km/h
    assert "topology: series" in text and "  speed_changes:" not in text and "{curve: 0" not in text
    assert "  bandwidth_ratio:" not in text
    spec_path.write_text(text, encoding="utf-8")
    directory = write_gains(tmp_path / "results", Structure.F_PII, schedule=False)
    document = yaml.safe_load((directory / "gains.yaml").read_text(encoding="utf-8"))
    document["spec_sha256"] = spec_sha256(spec_path)
    document["spec_name"] = "t2000"  # this spec's results (another spec's name fails first)
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(directory)
    assert run_export(directory, "c") == 0
    document["gains"]["kp1"] = 0.4  # re-tuned after the export: schedule.h is stale
    (directory / "gains.yaml").write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    record_passed_check(directory)
    result = run_tuner("check", str(spec_path), str(directory), timeout=300)
    assert result.returncode == 1
    assert f"tuner: check failed: {directory / 'schedule.h'}: made from a gains.yaml of sha256" in result.stderr
    assert "exported file(s)" in result.stdout
    assert "limits applied: lateral peak <= 8 mm; Ms <= 1.8" in result.stdout  # the spec's own limits


def test_help_lists_exit_codes_examples_and_environment() -> None:
    result = run_tuner("--help")
    assert result.returncode == 0
    for text in ("exit codes:", "examples:", "environment:", "TUNER_CACHE", "TUNER_COMPILE", "XDG_CACHE_HOME"):
        assert text in result.stdout, text
    assert "  CC " in result.stdout and "DASK_SCHEDULER_ADDRESS" in result.stdout and "--scheduler" in result.stdout
