"""The command line: parse, load, call, write. Only here do errors become exit codes.

Exit codes: 0 every spec holds (or the command did its job), 1 a spec is not met,
2 bad input (one line on stderr naming the field or file, nothing written).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from tuner import __version__
from tuner.errors import TunerError

__all__ = ["main", "build_parser"]


def _analyze(arguments: argparse.Namespace) -> int:
    from tuner.figures import evaluate
    from tuner.report import evaluation_json, print_evaluation
    from tuner.results import read_gains_file
    from tuner.spec import load_spec

    _curves_spec(arguments.spec, "analyze")
    spec = load_spec(arguments.spec)
    if arguments.gains is not None:
        gains = read_gains_file(arguments.gains, spec.controller.structure).gains
        source = str(arguments.gains)
    elif spec.controller.gains is not None:
        gains = dict(spec.controller.gains)
        source = "the spec's controller.gains"
    else:
        raise TunerError("controller.gains: missing; give gains in the spec or pass --gains FILE")
    evaluation = evaluate(spec, gains)
    if arguments.json:
        print(evaluation_json(evaluation, {"gains": gains}))
    else:
        gain_text = ", ".join(f"{key} = {value:.6g}" for key, value in gains.items())
        controller = f"{spec.controller.structure.value} {spec.controller.topology.value}"
        print_evaluation(evaluation, f"{spec.name}: {controller}, gains from {source}: {gain_text}")
    return 0


def _tune(arguments: argparse.Namespace) -> int:
    from tuner.tune_command import run_tune

    _curves_spec(arguments.spec, "tune")
    return run_tune(Path(arguments.spec), arguments.output)


def _curves_spec(path: str, command: str) -> None:
    """Refuse a route spec (``track.route_file``) in a command that takes ``track.curves``."""
    from tuner.spec import load_spec

    if load_spec(path).track.route_file is not None:
        raise TunerError(
            f"track.route_file: `tuner {command}` takes a spec with track.curves; check a route with "
            "`tuner route SPEC DIR`"
        )


def _use_executor(arguments: argparse.Namespace) -> None:
    from tuner.executor import configure

    configure(scheduler=arguments.scheduler, scheduler_file=arguments.scheduler_file, progress=not arguments.json)


def _check(arguments: argparse.Namespace) -> int:
    from tuner.check import run_check

    _curves_spec(arguments.spec, "check")
    _use_executor(arguments)
    return run_check(Path(arguments.spec), Path(arguments.directory), as_json=arguments.json)


def _route(arguments: argparse.Namespace) -> int:
    from tuner.route_check import run_route

    _use_executor(arguments)
    return run_route(Path(arguments.spec), Path(arguments.directory), as_json=arguments.json)


def _export(arguments: argparse.Namespace) -> int:
    from tuner.export import run_export

    return run_export(Path(arguments.directory), arguments.format)


def _scheduler_options(parser: argparse.ArgumentParser) -> None:
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="Dask scheduler to run on (default: $DASK_SCHEDULER_ADDRESS, else local)"
    )
    where.add_argument("--scheduler-file", metavar="FILE", type=Path, help="run on the Dask scheduler of this file")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``tuner`` command."""
    parser = argparse.ArgumentParser(
        prog="tuner", description="Tune and verify the feed-forward cascade PI steering controller of a tram."
    )
    parser.add_argument("--version", action="version", version=f"tuner {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)

    analyze = commands.add_parser("analyze", help="figures of given gains at every speed x curve")
    analyze.add_argument("spec", help="spec file (YAML)")
    analyze.add_argument("--gains", type=Path, help="gains file (gains.yaml); default: the spec's controller.gains")
    analyze.add_argument("--json", action="store_true", help="print one JSON document instead of the table")
    analyze.set_defaults(handler=_analyze)

    tune = commands.add_parser("tune", help="tune the gains; writes DIR (default results/<name>/)")
    tune.add_argument("spec", help="spec file (YAML)")
    tune.add_argument("-o", "--output", type=Path, default=None, help="results directory")
    tune.set_defaults(handler=_tune)

    for name, help_text, spec_help, directory_help, handler in (
        ("check", "re-verify a results directory independently", "spec file (YAML)", "", _check),
        (
            "route",
            "check a results directory's gains on every curve of a route",
            "route spec file (YAML with track.route_file)",
            "; route.csv is written there",
            _route,
        ),
    ):
        gate = commands.add_parser(name, help=help_text)
        gate.add_argument("spec", help=spec_help)
        gate.add_argument("directory", help=f"results directory holding gains.yaml{directory_help}")
        gate.add_argument("--json", action="store_true", help="print one JSON document instead of the report")
        _scheduler_options(gate)
        gate.set_defaults(handler=handler)

    export = commands.add_parser("export", help="write the gain schedule for the controller")
    export.add_argument("directory", help="results directory holding gains.yaml")
    export.add_argument("--format", default="json,csv,c,st", help="comma-separated: json, csv, c, st")
    export.set_defaults(handler=_export)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    arguments = build_parser().parse_args(argv)
    try:
        return arguments.handler(arguments)
    except TunerError as error:
        print(f"tuner: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
