"""The README's worked examples are what the commands print (issue 24, the README).

Issue 24: the README's `analyze` example was stale (today's output also fails
bandwidth_ratio at 12 and 18 km/h). Each example block is marked with its command
(scripts/readme_examples.py); the test runs the command as a user would, at 80 columns
off a terminal, and compares its output to the block with the parts that change from
run to run masked (the solve time, the stage lines' clocks). When one fails, re-run
``python scripts/readme_examples.py --write`` and read the diff.
"""

from __future__ import annotations

import importlib.util
import sys

import pytest
from conftest import ROOT

_SPEC = importlib.util.spec_from_file_location("readme_examples", ROOT / "scripts" / "readme_examples.py")
readme_examples = importlib.util.module_from_spec(_SPEC)
sys.modules["readme_examples"] = readme_examples  # its dataclass looks its module up there
_SPEC.loader.exec_module(readme_examples)

EXAMPLES = {example.command: example for example in readme_examples.examples(readme_examples.README.read_text())}


def test_the_readme_marks_its_worked_examples():
    assert {"tuner analyze specs/t2000.yaml", "tuner tune specs/t2000.yaml", "tuner init tram.yaml"} <= set(EXAMPLES)


def test_masking_hides_only_what_changes_from_run_to_run():
    # the solve time and a stage line's clock are masked, whatever their digits, and a
    # longer time that moves rich's line wrap does not count; a figure does
    one = "converged, verified: lateral_peak = 2.854 in 50.18 s, 345 IPOPT\niterations\nstage 2 of 7 (x), 0:08 of the"
    other = "converged, verified: lateral_peak = 2.854 in 123.4 s, 345\nIPOPT iterations\nstage 2 of 7 (x), 1:02 of the"
    assert readme_examples.masked(one) == readme_examples.masked(other)
    assert readme_examples.masked(one) != readme_examples.masked(one.replace("2.854", "2.855"))
    assert readme_examples.masked("0.3309 │  1.54 │") == "0.3309 │ 1.54 │"  # the figures stay


@pytest.mark.parametrize("command", ["tuner analyze specs/t2000.yaml", "tuner init tram.yaml"])
def test_quick_examples_are_what_the_commands_print(command):
    example = EXAMPLES[command]
    assert readme_examples.masked(readme_examples.run(command)) == readme_examples.masked(example.output), (
        f"README.md's example of `{command}` is stale: python scripts/readme_examples.py --write"
    )


@pytest.mark.long
def test_the_tune_example_is_what_tune_prints():
    # minutes: the whole t2000 tune (README: about 80 s on a quiet 2-core machine), run in
    # a scratch copy of specs/ so that the repository's results/t2000 is left alone
    command = "tuner tune specs/t2000.yaml"
    assert readme_examples.masked(readme_examples.run(command)) == readme_examples.masked(EXAMPLES[command].output), (
        f"README.md's example of `{command}` is stale: python scripts/readme_examples.py --write --only tune"
    )
