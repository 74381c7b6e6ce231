"""A schedule's answer does not depend on the number of processes that design it.

The breakpoint chain runs as two chains side by side (tuner.design.pipeline.breakpoint_chain:
down from the highest breakpoint, up from the lowest), each breakpoint from a start that
depends only on its neighbour's answer, and the schedule NLP holds the breakpoints the
worst case leaves free near that start (tuner.design.problem.FIDELITY). So one process
and two give the same bits: the same runs from the same starts, whichever ends first.
"""

from __future__ import annotations

from tests.helpers import run_main
from tests.helpers.small_spec import small_spec_data, write_small_spec
from tuner.design.pipeline import chain_sources

# what is meant to differ: the solve time (tuner.design.gains_files.run_json), and the report's
# page, which quotes the command that wrote it (its --workers too)
_VARIES = {"run.json", "index.html"}


def test_the_chain_is_two_chains_meeting_in_the_middle():
    # t2000's breakpoints (specs/t2000.yaml: 6 to 18 km/h every 2): 18 -> 16 -> 14 -> 12
    # down from the top, 6 -> 8 -> 10 up from the bottom
    assert chain_sources([6, 8, 10, 12, 14, 16, 18]) == {
        6: None,
        8: 6,
        10: 8,
        12: 14,
        14: 16,
        16: 18,
        18: None,
    }
    assert chain_sources([10, 12, 14]) == {10: None, 12: 14, 14: None}
    assert chain_sources([12]) == {12: None}


def test_a_schedule_is_the_same_bytes_on_one_process_and_on_two(tmp_path):
    # the small spec (tests/helpers/small_spec.py) scheduled over 10 to 14 km/h every 2 km/h: the
    # breakpoints 14 and 10 start side by side on two processes, 12 from 14's answer.
    # Every file the tune writes (the schedule in gains.yaml, its verification, the
    # figures, the sensitivities, the report's figures) is the same, but the run's time.
    data = small_spec_data()
    data["operating"] = {"speeds_kmh": [10, 14], "schedule_step_kmh": 2}
    spec = write_small_spec(tmp_path / "schedule.yaml", data)
    written = {}
    for workers in ("1", "2"):
        directory = tmp_path / f"workers{workers}"
        code, out, err = run_main("tune", str(spec), "-o", str(directory), "--workers", workers)
        assert code == 0, out + err
        files = sorted(path for path in directory.rglob("*") if path.is_file() and path.name not in _VARIES)
        written[workers] = {str(path.relative_to(directory)): path.read_bytes() for path in files}
    assert {"gains.yaml", "schedule_verification.csv", "figures.json", "report/schedule.png"} <= set(written["1"])
    assert set(written["1"]) == set(written["2"])
    for name, content in written["1"].items():
        assert content == written["2"][name], name
    assert b"12 km/h alone from neighbour" in written["1"]["gains.yaml"]
