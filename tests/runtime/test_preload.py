"""tuner.runtime.preload and Executor.start: the report's modules imported while the
design runs, after the workers exist."""

import multiprocessing
import sys

from tuner.runtime.executor import Executor, ExecutorSettings
from tuner.runtime.preload import imports_meanwhile


def test_the_modules_are_imported_once_the_block_ends_and_a_failing_one_is_left_alone(monkeypatch):
    for name in ("colorsys", "this_module_does_not_exist"):
        monkeypatch.delitem(sys.modules, name, raising=False)
    with imports_meanwhile(["this_module_does_not_exist", "colorsys"]):
        pass
    assert "this_module_does_not_exist" not in sys.modules  # its user raises, where it is needed
    assert "colorsys" in sys.modules


def test_start_forks_the_local_processes_at_once_and_none_for_one_process():
    before = set(multiprocessing.active_children())
    with Executor(ExecutorSettings(workers=2, progress=False)) as executor:
        executor.start()
        started = set(multiprocessing.active_children()) - before
        assert len(started) == 2
        assert executor.map(abs, [-1, -2, -3]) == [1, 2, 3]
        assert set(multiprocessing.active_children()) - before == started  # no fork after start
    with Executor(ExecutorSettings(workers=1, progress=False)) as executor:
        executor.start()
        assert set(multiprocessing.active_children()) - before == set()
