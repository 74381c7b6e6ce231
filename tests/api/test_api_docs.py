"""docs/api.md's examples run as written, and give the verdict the command line gives.

Every ``python`` block of docs/api.md runs, in order and in one namespace, in a
directory whose ``tram.yaml`` is the small spec (tests/helpers/small_spec.py); then ``tuner
tune`` of the same spec, in a subprocess, must reach the verdict the example's
``design`` holds, and the export must follow the two verdicts.
"""

from __future__ import annotations

import re

from tests.helpers import ROOT, run_tuner
from tests.helpers.small_spec import write_small_spec

API_DOCS = ROOT / "docs" / "api.md"


def code_blocks(text: str) -> list[str]:
    """The ``python`` fenced blocks of a Markdown text, in order."""
    return re.findall(r"^```python\n(.*?)^```$", text, flags=re.MULTILINE | re.DOTALL)


def test_the_code_blocks_are_found():
    blocks = code_blocks("text\n```python\nx = 1\n```\n\n```sh\nls\n```\n```python\ny = 2\n```\n")
    assert blocks == ["x = 1\n", "y = 2\n"]


def test_every_example_runs_and_gives_the_verdict_of_the_command_line(tmp_path, monkeypatch, capsys):
    write_small_spec(tmp_path / "tram.yaml")
    monkeypatch.chdir(tmp_path)
    blocks = code_blocks(API_DOCS.read_text(encoding="utf-8"))
    assert len(blocks) == 6  # load, analyze, tune, check, export, report
    namespace: dict[str, object] = {}
    for number, block in enumerate(blocks, start=1):
        exec(compile(block, f"docs/api.md, block {number}", "exec"), namespace)
    printed = capsys.readouterr().out
    design, outcome, exported = namespace["design"], namespace["outcome"], namespace["exported"]
    assert design.verdict in printed and "[the one gain set] " in printed  # the progress events were drawn
    cli = run_tuner("tune", "tram.yaml", "-o", "cli", "--time-limit", "120", cwd=tmp_path)  # as the example
    assert cli.returncode in (0, 1), cli.stderr
    assert design.met == (cli.returncode == 0), cli.stdout[-2000:]
    assert (tmp_path / "cli" / "gains.yaml").read_bytes() == (tmp_path / "results" / "tram" / "gains.yaml").read_bytes()
    assert outcome.verdict in ("passed", "failed")
    assert exported.verified == (design.met and outcome.passed)
    assert (exported.refused is None) == exported.verified
    assert namespace["page"].page.resolve() == tmp_path / "results" / "tram" / "report" / "index.html"
