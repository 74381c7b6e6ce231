"""The dependencies are locked, and CI runs the README's test command.

``requirements.lock`` is a pip constraints file with the exact version of every
package ``pip install '.[test]'`` needs (scripts/make_lock.py); the README's two
commands and ``.ci/run`` install with it, and ``gains.yaml`` records the versions that
made it under ``software:`` (the reader takes files with or without it). ``.ci/run``
runs the README's test command itself, so the command a reader copies is the one CI
runs.
"""

from __future__ import annotations

import re
import tomllib
from importlib import metadata

import yaml

from tests.helpers import ROOT, T2000_GAINS
from tuner.design.gains_files import SOFTWARE, software_versions
from tuner.results.gains import read_gains_file

LOCK = ROOT / "requirements.lock"
CORE = ("casadi", "numpy", "scipy", "cvxpy", "clarabel", "control", "pydantic", "pyyaml", "matplotlib")


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _lock() -> dict[str, str]:
    pins = {}
    for line in LOCK.read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            name, separator, version = line.partition("==")
            assert separator and version.strip(), f"not an exact pin: {line!r}"
            pins[_canonical(name.strip())] = version.strip()
    return pins


def _requirement_name(text: str) -> str:
    return _canonical(re.match(r"[A-Za-z0-9][A-Za-z0-9._-]*", text).group(0))


def _pip_installs(text: str) -> list[str]:
    return [line for line in text.splitlines() if "pip install" in line and not line.lstrip().startswith("#")]


def _readme_commands() -> list[str]:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Set up", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```sh\n(.*?)\n```", section, re.DOTALL)


def test_ci_and_the_readmes_two_commands_install_with_the_lock():
    ci = _pip_installs((ROOT / ".ci" / "run").read_text(encoding="utf-8"))
    assert ci and all("-c requirements.lock" in line for line in ci), ci
    commands = _readme_commands()
    assert len(commands) == 2, commands  # the main job and the test command
    for command in commands:
        installs = re.findall(r"pip install[^&]*", command)
        assert installs and all("-c requirements.lock" in install for install in installs), command


def test_ci_runs_the_readmes_test_command_with_the_linters_and_the_type_check():
    main_job, test_command = _readme_commands()
    assert "tuner tune specs/t2000.yaml" in main_job
    ci_lines = (ROOT / ".ci" / "run").read_text(encoding="utf-8").splitlines()
    assert test_command in ci_lines, "the README's test command is not a line of .ci/run"
    for step in ("ruff check tuner tests", "ruff format --check tuner tests", "mypy tuner", "python -m pytest"):
        assert step in test_command, step


def test_every_dependency_and_test_extra_is_pinned():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    pins = _lock()
    needed = [*project["dependencies"], *project["optional-dependencies"]["test"]]
    missing = [text for text in needed if _requirement_name(text) not in pins]
    assert not missing, missing
    assert "tuner" not in pins


def test_the_installed_core_packages_are_the_locked_versions():
    pins = _lock()
    for name in CORE:
        assert metadata.version(name) == pins[_canonical(name)], name


def test_gains_yaml_records_the_software_and_the_reader_takes_it_or_not(tmp_path):
    versions = software_versions()
    assert list(versions) == ["python", *SOFTWARE]
    assert all(versions[name] == metadata.version(name) for name in SOFTWARE)
    document = yaml.safe_load(T2000_GAINS.read_text(encoding="utf-8"))
    document.pop("software", None)
    without = tmp_path / "without.yaml"
    without.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    document["software"] = versions
    with_it = tmp_path / "with.yaml"
    with_it.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    assert "software" not in read_gains_file(without).metadata
    assert read_gains_file(with_it).metadata["software"] == versions
    assert read_gains_file(with_it).schedule == read_gains_file(without).schedule
