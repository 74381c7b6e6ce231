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

_WIDE = "every column, however wide (default: the tables fit 80 columns)"


def _analyze(arguments: argparse.Namespace) -> int:
    from tuner.figures import evaluate
    from tuner.report import evaluation_json, print_evaluation
    from tuner.results import read_gains_file
    from tuner.spec import load_spec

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
        print_evaluation(
            evaluation, f"{spec.name}: {controller}, gains from {source}: {gain_text}", wide=arguments.wide
        )
    return 0


def _tune(arguments: argparse.Namespace) -> int:
    from tuner.tune_command import run_tune

    return run_tune(Path(arguments.spec), arguments.output, wide=arguments.wide)


def _check(arguments: argparse.Namespace) -> int:
    from tuner.check import run_check

    return run_check(
        Path(arguments.spec),
        Path(arguments.directory),
        as_json=arguments.json,
        verbose=arguments.verbose,
        wide=arguments.wide,
    )


def _report(arguments: argparse.Namespace) -> int:
    from tuner.report_command import run_report

    return run_report(Path(arguments.directory), arguments.spec, arguments.figure)


def _export(arguments: argparse.Namespace) -> int:
    from tuner.export import run_export

    return run_export(Path(arguments.directory), arguments.format)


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
    analyze.add_argument("--wide", action="store_true", help=_WIDE)
    analyze.set_defaults(handler=_analyze)

    tune = commands.add_parser("tune", help="tune the gains; writes DIR (default results/<name>/)")
    tune.add_argument("spec", help="spec file (YAML)")
    tune.add_argument("-o", "--output", type=Path, default=None, help="results directory")
    tune.add_argument("--wide", action="store_true", help=_WIDE)
    tune.set_defaults(handler=_tune)

    check = commands.add_parser("check", help="re-verify a results directory independently")
    check.add_argument("spec", help="spec file (YAML)")
    check.add_argument("directory", help="results directory holding gains.yaml")
    check.add_argument("--json", action="store_true", help="print one JSON document instead of the report")
    check.add_argument("--verbose", action="store_true", help="every point of every model, not only those at a limit")
    check.add_argument("--wide", action="store_true", help=_WIDE)
    check.set_defaults(handler=_check)

    report = commands.add_parser("report", help="write DIR/report/index.html: the tuning report with its figures")
    report.add_argument("directory", help="results directory holding gains.yaml")
    report.add_argument("--spec", type=Path, default=None, help="spec file (default: specs/<spec_name>.yaml)")
    report.add_argument("--figure", default=None, help="redraw only this figure's PNG (its name on the page)")
    report.set_defaults(handler=_report)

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
