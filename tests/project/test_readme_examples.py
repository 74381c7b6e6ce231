"""The worked examples of README.md and docs/tutorial.md are what the commands print.

Each example block is marked with its command (scripts/readme_examples.py); the test
runs the command as a user would, at 80 columns off a terminal, and compares its output
to the block with the parts that change from run to run masked (the solve time, the
stage lines' clocks). The tutorial is one session: its commands run in order in one
scratch directory, with the spec file it shows written where it shows it. When one
fails, re-run ``python scripts/readme_examples.py --write`` and read the diff.
"""

from __future__ import annotations

import importlib.util
import sys

import pytest
import yaml

from tests.helpers import ROOT
from tuner.spec.schema import Spec

_SPEC = importlib.util.spec_from_file_location("readme_examples", ROOT / "scripts" / "readme_examples.py")
readme_examples = importlib.util.module_from_spec(_SPEC)
sys.modules["readme_examples"] = readme_examples  # its dataclass looks its module up there
_SPEC.loader.exec_module(readme_examples)

README, TUTORIAL = readme_examples.DOCUMENTS


def _blocks(document):
    return readme_examples.examples(document.path.read_text(encoding="utf-8"))


def test_the_readme_has_one_worked_example_and_the_tutorial_walks_from_init_to_export():
    assert [block.command for block in _blocks(README)] == ["tuner analyze specs/t2000.yaml"]
    commands = [block.command.split()[:2] for block in _blocks(TUTORIAL) if block.kind == "example"]
    assert commands[0] == ["tuner", "init"] and commands[-1] == ["tuner", "export"], commands
    assert ["tuner", "tune"] in commands and ["tuner", "check"] in commands


def test_the_tutorials_spec_is_a_valid_spec_of_its_own():
    (spec_block,) = [block for block in _blocks(TUTORIAL) if block.kind == "file"]
    document = yaml.safe_load(spec_block.output)
    spec = Spec.model_validate(document)
    assert spec.name == "tram"
    assert spec.vehicle.wheelbase_m != 6.5  # not the template's tram: the reader's own


def test_masking_hides_only_what_changes_from_run_to_run():
    # the solve time and a stage line's clock are masked, whatever their digits, and a
    # longer time that moves rich's line wrap does not count; a figure does
    one = "converged, verified: lateral_peak = 2.854 in 50.18 s, 345 IPOPT\niterations\nstage 2 of 7 (x), 0:08 of the"
    other = "converged, verified: lateral_peak = 2.854 in 123.4 s, 345\nIPOPT iterations\nstage 2 of 7 (x), 1:02 of the"
    assert readme_examples.masked(one) == readme_examples.masked(other)
    assert readme_examples.masked(one) != readme_examples.masked(one.replace("2.854", "2.855"))
    assert readme_examples.masked("stage 1 of 3 (the models), 0:19") == readme_examples.masked(
        "stage 1 of 3 (the models), 0:00"
    )
    assert readme_examples.masked("0.3309 │  1.54 │") == "0.3309 │ 1.54 │"  # the figures stay


def test_the_heartbeat_lines_go_on_both_sides_and_the_stage_lines_stay():
    # a long stage's heartbeats (one every 30 s, so as many as the machine is slow) go,
    # wherever they fall; the line each stage prints when it starts stays and counts
    first = "stage 1 of 3 (the breakpoints alone), 0:01 of the 5:00 budget, 0% of the stage\n"
    second = "stage 2 of 3 (the schedule), 0:05 of the 5:00 budget\n"
    quiet = first + second + "converged\n"
    beats = (
        first
        + "stage 1 of 3 (the breakpoints alone), 0:31 of the 5:00 budget, 40% of the stage: 7 breakpoints (local)\n"
        + "stage 1 of 3 (the breakpoints alone), 1:01 of the 5:00 budget, 80% of the stage: 7 breakpoints (local)\n"
        + second
        + "stage 2 of 3 (the schedule), 1:35 of the 5:00 budget: the schedule's NLP\n"
        + "converged\n"
    )
    masked = readme_examples.masked
    assert masked(beats) == masked(quiet)
    assert masked(quiet) != masked(quiet.replace("(the schedule)", "(the box search)"))  # a stage line counts
    assert masked(quiet) != masked(quiet.replace("converged", "did not converge"))


def test_the_readme_example_is_what_the_command_prints():
    assert readme_examples.stale(README) == [], "README.md is stale: python scripts/readme_examples.py --write"


@pytest.mark.long
def test_the_tutorial_is_what_its_commands_print():
    # a minute or two: a tune and a check of the tutorial's tram, in a scratch directory
    assert readme_examples.stale(TUTORIAL) == [], (
        "docs/tutorial.md is stale: python scripts/readme_examples.py --write --only docs/tutorial.md"
    )
