"""The worked examples of README.md and docs/tutorial.md, run for real:
``python scripts/readme_examples.py --write``.

Each example is a command in a marker comment followed by a ``text`` block holding its
output::

    <!-- example: tuner analyze specs/t2000.yaml -->
    ```text
    ...
    ```

This script runs each command as a user would (``python -m tuner ...`` at 80 columns,
off a terminal) and either rewrites the blocks with what the commands print
(``--write``) or exits 1 when one differs from what the command prints now
(``--check``, the default; ``tests/project/test_readme_examples.py`` does the same).

- README.md's examples run each alone, in a scratch copy of ``specs/``, so that one
  that writes leaves the repository's ``results/`` alone.
- docs/tutorial.md is one session: its examples run in order in one empty scratch
  directory, and a file block (``<!-- file: tram.yaml -->`` followed by a ``yaml``
  block) writes that file there when the session reaches it, as the reader's editor
  would.

Parts that differ from run to run are masked before the comparison (:data:`VOLATILE`):
the solve time, the clocks of the stage lines; the heartbeat lines a long stage prints
(their number depends on the machine's speed) are dropped on both sides. ``--only PATH`` runs one document
(``README.md`` or ``docs/tutorial.md``).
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
TUTORIAL = ROOT / "docs" / "tutorial.md"
WIDTH = 80

_BLOCK = re.compile(
    r"<!-- (?P<kind>example|file): (?P<command>[^>]*?) -->\n```(?:text|yaml)\n(?P<output>.*?)```", re.DOTALL
)
VOLATILE = (  # what changes from run to run, and what it is shown as
    (re.compile(r"\bin \d+(\.\d+)? s\b"), "in <time> s"),  # the solve time
    (re.compile(r"\b\d+:\d\d(:\d\d)?\b"), "<m:ss>"),  # a stage line's clock
)


@dataclass(frozen=True)
class Document:
    """A document with worked examples, and how its examples run."""

    path: Path
    session: bool  # True: in order in one scratch directory; False: each alone in a copy of specs/
    shown: str  # the scratch directory, as the document shows it


DOCUMENTS = (
    Document(README, session=False, shown="/path/to/your/checkout"),
    Document(TUTORIAL, session=True, shown="/path/to/your/tram"),
)


@dataclass(frozen=True)
class Example:
    """One block: an example (its command and the output the document holds for it) or a
    file the session writes (its name and its text)."""

    kind: str  # "example" or "file"
    command: str  # the command, or the file's name
    output: str  # the command's output, or the file's text
    start: int  # where the output sits in the document's text
    end: int


def examples(text: str) -> list[Example]:
    """Every marked block of a document's text, in order."""
    return [
        Example(match["kind"], match["command"], match["output"], match.start("output"), match.end("output"))
        for match in _BLOCK.finditer(text)
    ]


def masked(text: str) -> str:
    """``text`` without its heartbeat lines, with its :data:`VOLATILE` parts masked and its
    whitespace runs made one space (a longer time moves where rich wraps a line).

    Off a terminal a long stage prints its line again with the status message every 30 s
    (``tuner.runtime.display.HEARTBEAT_S``): how many depends on the machine's speed, so
    every such line goes, on both sides; the line each stage prints when it starts stays.
    A progress line is always one line of the output (the display does not wrap it)."""
    for pattern, shown in VOLATILE:
        text = pattern.sub(shown, text)
    kept = [line for line in text.splitlines() if not _HEARTBEAT.match(line)]
    return " ".join(" ".join(kept).split())


# a stage's line with the status message after it: "stage 2 of 8 (the schedule), <m:ss> of
# the <m:ss> budget[, 40% of the stage]: <message>" (the stage's own first line has no message)
_HEARTBEAT = re.compile(r"stage \d+ of \d+ \(.*?\), <m:ss>( of the <m:ss> budget)?(, \d+% of the stage)?:( |$)")


def run(command: str, directory: Path | None = None, shown: str = DOCUMENTS[0].shown) -> str:
    """What ``command`` (``tuner ...``) prints on stdout, run in ``directory`` (by default a
    scratch copy of ``specs/``), with that directory shown as ``shown``."""
    words = command.split()
    if words[0] != "tuner":
        raise ValueError(f"an example's command starts with tuner, got {command!r}")
    if directory is None:
        with tempfile.TemporaryDirectory() as scratch:
            shutil.copytree(ROOT / "specs", Path(scratch) / "specs")
            return run(command, Path(scratch), shown)
    environment = dict(os.environ, PYTHONPATH=str(ROOT), COLUMNS=str(WIDTH))
    environment.pop("TERM", None)
    completed = subprocess.run(
        [sys.executable, "-m", "tuner", *words[1:]],
        cwd=directory,
        env=environment,
        capture_output=True,
        text=True,
        timeout=3600,
    )
    if completed.returncode not in (0, 1):
        raise RuntimeError(f"{command}: exit {completed.returncode}: {completed.stderr[-2000:]}")
    return completed.stdout.replace(os.path.realpath(directory), shown).replace(str(directory), shown)


def outputs(document: Document, blocks: list[Example]) -> list[str]:
    """What each of ``blocks`` holds when run now: a command's output, a file's own text."""
    if not document.session:
        return [
            run(block.command, shown=document.shown) if block.kind == "example" else block.output for block in blocks
        ]
    found = []
    with tempfile.TemporaryDirectory() as scratch:
        for block in blocks:
            if block.kind == "file":
                (Path(scratch) / block.command).write_text(block.output, encoding="utf-8")
                found.append(block.output)
            else:
                found.append(run(block.command, Path(scratch), document.shown))
    return found


def stale(document: Document, write: bool = False) -> list[str]:
    """The commands whose block in ``document`` is not what they print now; with ``write``
    the document is rewritten with what they print."""
    text = document.path.read_text(encoding="utf-8")
    blocks = examples(text)
    found = outputs(document, blocks)
    differing = []
    for block, output in reversed(list(zip(blocks, found, strict=True))):  # from the end: earlier offsets stay valid
        if masked(output) != masked(block.output) or (write and output != block.output):
            differing.append(block.command)
            text = text[: block.start] + output + text[block.end :]
    if write and differing:
        document.path.write_text(text, encoding="utf-8")
    return differing[::-1]


def main(argv: list[str]) -> int:
    """``--write`` or ``--check`` (default), optionally ``--only PATH``."""
    write = "--write" in argv
    only = argv[argv.index("--only") + 1] if "--only" in argv else None
    failed = False
    for document in DOCUMENTS:
        name = document.path.relative_to(ROOT).as_posix()
        if only is not None and only != name:
            continue
        for command in stale(document, write):
            failed = True
            print(f"{name}: the example of `{command}` {'rewritten' if write else 'is not what it prints now'}")
    return 1 if failed and not write else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
