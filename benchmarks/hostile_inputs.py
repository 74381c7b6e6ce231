"""Count the hostile cases of ``tests/spec/test_fuzz.py`` that break the input contract.

Runs exactly the cases the fuzz suite runs (the same hypothesis properties, fixed
``max_examples``, ``derandomize=True``), but judges each one in a forked child with a
memory limit and a time limit, and counts the violations instead of stopping at the
first. That way it can be pointed at any tree of the tool, including one whose
readers hang, recurse or exhaust memory on these inputs: the tests and the property
come from this worktree, the ``tuner`` package from ``PYTHONPATH``.

Run (about a minute on two cores)::

    PYTHONPATH=/path/to/other/tree python benchmarks/hostile_inputs.py   # any tree of the tool
    PYTHONPATH=. python benchmarks/hostile_inputs.py                     # this tree: 0 violations

Prints the cases per property, the violations by kind, and one example of each kind.
"""

from __future__ import annotations

import collections
import os
import pickle
import resource
import signal
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the checkout: its tests package

from tests.spec import test_fuzz  # after the checkout is on the path

MEMORY_ROOM_BYTES = 2 << 30  # a child may map 2 GiB more than the parent has; past that, allocations fail
CHILD_LIMIT_S = 90  # past the suite's own 60 s limit: a child this slow has hung in C code


def forked_violation(*arguments) -> str | None:
    """:func:`test_fuzz.violation` in a forked child, bounded in memory and time."""
    reader, writer = os.pipe()
    child = os.fork()
    if child == 0:  # the child: judge, send the verdict, leave without cleanup
        os.close(reader)
        mapped = int(Path("/proc/self/statm").read_text().split()[0]) * os.sysconf("SC_PAGE_SIZE")
        resource.setrlimit(resource.RLIMIT_AS, (mapped + MEMORY_ROOM_BYTES, mapped + MEMORY_ROOM_BYTES))
        try:
            verdict = test_fuzz.violation(*arguments)
        except BaseException as error:  # anything at all is a verdict here
            verdict = f"traceback: {type(error).__name__}"
        os.write(writer, pickle.dumps((verdict, test_fuzz.LAST_EXIT[0])))
        os._exit(0)
    os.close(writer)
    test_fuzz.LAST_EXIT[0] = None
    deadline = time.monotonic() + CHILD_LIMIT_S
    while time.monotonic() < deadline:
        done, status = os.waitpid(child, os.WNOHANG)
        if done:
            break
        time.sleep(0.01)
    else:
        os.kill(child, signal.SIGKILL)
        os.waitpid(child, 0)
        os.close(reader)
        return f"hang: no answer after {CHILD_LIMIT_S} s"
    data = b""
    while chunk := os.read(reader, 1 << 16):
        data += chunk
    os.close(reader)
    if os.WIFSIGNALED(status):
        return f"crash: signal {os.WTERMSIG(status)}"
    if not data:
        return "crash: no verdict"
    verdict, test_fuzz.LAST_EXIT[0] = pickle.loads(data)
    return verdict


def warm_up(scratch: Path) -> None:
    """One valid run of each command here, so every child starts with the imports and
    caches loaded instead of paying for them again."""
    spec = scratch / "mini.yaml"
    spec.write_bytes(test_fuzz.MINI_SPEC_BYTES)
    results = scratch / "warm"
    results.mkdir()
    gains = test_fuzz.yaml.safe_dump(test_fuzz.gains_for(test_fuzz.MINI_SPEC_BYTES))
    (results / "gains.yaml").write_text(gains, encoding="utf-8")
    for arguments in (["analyze", str(test_fuzz.DEFAULT_SPEC)], ["check", str(spec), str(results)]):
        test_fuzz.run_main(*arguments)
    test_fuzz.run_main("export", str(results))


def main() -> None:
    test_fuzz.JUDGE = forked_violation
    test_fuzz.STOP_AT_FIRST = False
    import tuner

    print(f"tuner from {Path(tuner.__file__).parent}", flush=True)
    start = time.monotonic()
    with tempfile.TemporaryDirectory() as scratch:
        warm_up(Path(scratch))
        for name, prop in test_fuzz.PROPERTIES.items():
            before = len(test_fuzz.CASES)
            prop(Path(scratch))
            ran = test_fuzz.CASES[before:]
            violations = sum(found is not None for _, _, found, _ in ran)
            codes = collections.Counter(code for *_, code in ran)
            outcomes = ", ".join(f"exit {code}: {count}" for code, count in sorted(codes.items(), key=str))
            print(f"{name}: {len(ran)} cases ({outcomes}), {violations} violations", flush=True)
    cases = test_fuzz.CASES
    kinds = collections.Counter(_kind(found) for _, _, found, _ in cases if found)
    print(f"{len(cases)} cases in {time.monotonic() - start:.0f} s; {sum(kinds.values())} violations")
    for kind, count in kinds.most_common():
        command, recipe, found, _ = next(case for case in cases if case[2] and _kind(case[2]) == kind)
        print(f"  {count:4d} {kind}; e.g. {command} {str(recipe)[:100]}: {found[:140]}")


def _kind(found: str) -> str:
    """A violation's class: its first words, and for a traceback the exception's type."""
    parts = found.split(":")
    return ":".join(parts[:2]) if parts[0] == "traceback" else parts[0]


if __name__ == "__main__":
    main()
