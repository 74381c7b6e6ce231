"""The README's worked examples, run for real: ``python scripts/readme_examples.py --write``.

Each example in README.md is a command in a marker comment followed by a ``text``
block holding its output::

    <!-- example: tuner analyze specs/t2000.yaml -->
    ```text
    ...
    ```

This script runs each command as a user would (``python -m tuner ...`` at 80
columns, off a terminal), in a scratch copy of ``specs/`` so that an example that
writes (``tuner tune specs/t2000.yaml``) leaves the repository's ``results/`` alone,
and either rewrites the blocks with what the commands print (``--write``) or exits 1
when one differs from what the command prints now (``--check``; ``tests/test_readme_examples.py`` does the same).
Parts that differ from run to run are masked before the comparison
(:data:`VOLATILE`): the solve time, the stage lines' clocks, the scratch directory.
``--only WORD`` runs the examples whose command holds WORD.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
WIDTH = 80
SCRATCH = "/path/to/your/checkout"  # the scratch directory, as the README shows it

_BLOCK = re.compile(r"<!-- example: (?P<command>[^>]*?) -->\n```text\n(?P<output>.*?)```", re.DOTALL)
VOLATILE = (  # what changes from run to run, and what it is shown as
    (re.compile(r"\bin \d+(\.\d+)? s\b"), "in <time> s"),  # the solve time
    (re.compile(r"\b\d+:\d\d(:\d\d)? of the\b"), "<m:ss> of the"),  # a stage line's clock
)


@dataclass(frozen=True)
class Example:
    """One example: its command and the output the README holds for it."""

    command: str
    output: str
    start: int  # where the output sits in the README's text
    end: int


def examples(readme: str) -> list[Example]:
    """Every marked example of the README's text, in order."""
    return [
        Example(match["command"], match["output"], match.start("output"), match.end("output"))
        for match in _BLOCK.finditer(readme)
    ]


def masked(text: str) -> str:
    """``text`` with its :data:`VOLATILE` parts masked and its whitespace runs made one
    space (a longer time moves where rich wraps a line)."""
    for pattern, shown in VOLATILE:
        text = pattern.sub(shown, text)
    return " ".join(text.split())


def run(command: str) -> str:
    """What ``command`` (``tuner ...``) prints on stdout, run in a scratch copy of ``specs/``,
    with the scratch directory shown as :data:`SCRATCH`."""
    words = command.split()
    if words[0] != "tuner":
        raise ValueError(f"an example's command starts with tuner, got {command!r}")
    with tempfile.TemporaryDirectory() as scratch:
        shutil.copytree(ROOT / "specs", Path(scratch) / "specs")
        environment = dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS=str(WIDTH))
        environment.pop("TERM", None)
        completed = subprocess.run(
            [sys.executable, "-m", "tuner", *words[1:]],
            cwd=scratch,
            env=environment,
            capture_output=True,
            text=True,
            timeout=3600,
        )
        if completed.returncode not in (0, 1):
            raise RuntimeError(f"{command}: exit {completed.returncode}: {completed.stderr[-2000:]}")
        return completed.stdout.replace(os.path.realpath(scratch), SCRATCH).replace(scratch, SCRATCH)


def main(argv: list[str]) -> int:
    """``--write`` or ``--check`` (default), optionally ``--only WORD``."""
    write = "--write" in argv
    only = argv[argv.index("--only") + 1] if "--only" in argv else None
    readme = README.read_text(encoding="utf-8")
    stale = []
    for example in reversed(examples(readme)):  # from the end: the offsets before stay valid
        if only is not None and only not in example.command:
            continue
        output = run(example.command)
        if masked(output) != masked(example.output) or (write and output != example.output):
            stale.append(example.command)
            readme = readme[: example.start] + output + readme[example.end :]
    if write and stale:
        README.write_text(readme, encoding="utf-8")
    for command in stale:
        print(f"README.md: the example of `{command}` {'rewritten' if write else 'is not what it prints now'}")
    return 1 if stale and not write else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
