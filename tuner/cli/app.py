"""The command line: parse, load, call, write. Only here do errors become exit codes.

Exit codes: 0 every spec holds (or the command did its job), 1 a spec is not met (or
export refused unverified gains), 2 bad input (one line on stderr per field or file at
fault, nothing written), 130 interrupted (Ctrl-C, SIGINT), 141 the reader closed the
pipe (:mod:`tuner.cli.interrupt`).

Only :class:`~tuner.core.errors.TunerError` becomes exit 2: the readers turn every fault of
a user's file into one, so any other exception is a fault of the tool and keeps its
traceback.
"""

from __future__ import annotations

import argparse
import gc
import sys
import typing
from pathlib import Path

from tuner.cli.interrupt import install, quiet_broken_pipe
from tuner.cli.logs import show_library_logs
from tuner.core.errors import TunerError
from tuner.core.reader import clean
from tuner.core.version import __version__

__all__ = ["EPILOG", "main", "build_parser"]

EPILOG = """\
exit codes:
  0    every spec holds, or the command did its job
  1    a spec is not met (tune, check), a results directory is stale, another spec's or
       its exports do not match its gains.yaml (check), or export refused gains that
       were not verified
  2    bad input: one line on stderr for each field or file at fault; nothing written
  130  interrupted (Ctrl-C, kill -INT): "tuner: interrupted", the workers stopped
  141  stdout closed by its reader (tuner analyze --json | head): nothing more written

examples:
  tuner init tram.yaml                           a commented template spec to edit
  tuner analyze specs/t2000.yaml                 figures of the spec's own gains
  tuner tune specs/t2000.yaml                    tune; writes results/t2000/
  tuner check specs/t2000.yaml results/t2000     the independent gate (CI)
  tuner export results/t2000 --format c,st       schedule.h and schedule.st for the controller

environment:
  TUNER_CACHE            directory of the compiled simulation blocks
                         (default: $XDG_CACHE_HOME/tuner)
  XDG_CACHE_HOME         base of the default cache directory (default: ~/.cache)
  TUNER_COMPILE          0: run the simulation block in CasADi's virtual machine, compile nothing
  CC                     the C compiler for the simulation blocks (default: cc, else gcc)
  DASK_SCHEDULER_ADDRESS a Dask distributed scheduler to fan out on, as --scheduler ADDRESS
                         (where a command offers --scheduler)
"""

_WIDE = "every column, however wide (default: the tables fit 80 columns)"


def _analyze(arguments: argparse.Namespace) -> int:
    from tuner.api.analysis import analyze
    from tuner.results.figures_file import evaluation_json
    from tuner.results.speed_change_table import print_speed_changes
    from tuner.results.tables import print_evaluation

    _curves_spec(arguments.spec, "analyze")
    if arguments.elasticity is not None:
        return _elasticity(arguments)
    analysis = analyze(arguments.spec, arguments.gains)
    spec, gains, schedule = analysis.spec, analysis.gains, analysis.schedule
    if arguments.json:
        extra: dict[str, object] = {
            "gains": gains,
            "limits": list(analysis.limits),
            "robust_stability": {"stable": analysis.stability.stable, "line": analysis.stability.describe()},
            "speed_changes": [figures.as_dict() for figures in analysis.speed_changes],
        }
        print(evaluation_json(analysis.figures, extra))
        return 0
    print("limits applied: " + "; ".join(analysis.limits))
    gain_text = ", ".join(f"{key} = {value:.6g}" for key, value in gains.items())
    controller = f"{spec.controller.structure.value} {spec.controller.topology.value}"
    if schedule:
        title = (
            f"{spec.name}: {controller}, the schedule of {analysis.source} ({len(schedule)} breakpoints, interpolated)"
        )
    else:
        title = f"{spec.name}: {controller}, gains from {analysis.source}: {gain_text}"
    print_evaluation(analysis.figures, title, wide=arguments.wide)
    print(analysis.stability.describe())
    gains_used = f"the schedule of {analysis.source}" if schedule else f"gains from {analysis.source}"
    print_speed_changes(
        list(analysis.speed_changes), f"speed changes (design model, {gains_used})", wide=arguments.wide
    )
    return 0


def _elasticity(arguments: argparse.Namespace) -> int:
    """``analyze --elasticity KEY``: the figures the sensitivity tables differentiate, at the
    parameter 1% lower, nominal and 1% higher, and their central and one-sided elasticities."""
    import json

    from tuner.api.analysis import elasticities

    found = elasticities(arguments.spec, arguments.elasticity, arguments.gains)
    if arguments.json:
        print(json.dumps(found.document(), indent=2))
    else:
        print(found.text(), end="")
    return 0


def _tune(arguments: argparse.Namespace) -> int:
    from tuner.cli.tune import run_tune

    _curves_spec(arguments.spec, "tune")
    spec = _solver_options(arguments)
    _use_executor(arguments)
    return run_tune(Path(arguments.spec), arguments.output, wide=arguments.wide, force=arguments.force, spec=spec)


def _option_value(text: str, option: str, name: str) -> float | int:
    """``--time-limit`` / ``--workers`` read against the range of ``solver.<name>``:
    :class:`TunerError` naming the option, its range and what came."""
    from tuner.results.gains import field_range
    from tuner.spec.schema import Solver

    plausible = field_range(Solver, name)
    try:
        value = int(text) if plausible.integer else float(text)
    except ValueError:
        raise TunerError(plausible.refusal(option, text)) from None
    if not plausible.contains(value):
        raise TunerError(plausible.refusal(option, text))
    return value


_NUMBER_OPTIONS = (("time_limit", "--time-limit", "time_limit_s"), ("workers", "--workers", "workers"))


def _read_options(arguments: argparse.Namespace) -> None:
    """``--time-limit`` and ``--workers`` as numbers, held to the ranges of ``solver.time_limit_s``
    and ``solver.workers`` before anything is read or run."""
    for attribute, option, name in _NUMBER_OPTIONS:
        if getattr(arguments, attribute, None) is not None:
            setattr(arguments, attribute, _option_value(getattr(arguments, attribute), option, name))


def _solver_options(arguments: argparse.Namespace):
    """The spec with ``--time-limit`` and ``--workers`` (read by :func:`_read_options`) in
    its ``solver`` section; the spec file's own when neither is given. The fields the
    file leaves out stay unset, so the limits it applies are still marked as defaults."""
    from tuner.api.specs import load_spec, with_solver

    return with_solver(load_spec(arguments.spec), time_limit_s=arguments.time_limit, workers=arguments.workers)


def _curves_spec(path: str, command: str) -> None:
    """Refuse a route spec (``track.route_file``) in a command that takes ``track.curves``."""
    from tuner.spec.schema import load_spec

    if load_spec(path).track.route_file is not None:
        raise TunerError(
            f"track.route_file: `tuner {command}` takes a spec with track.curves; check a route with "
            "`tuner route SPEC DIR`"
        )


def _use_executor(arguments: argparse.Namespace) -> None:
    from tuner.runtime.executor import configure

    workers = getattr(arguments, "workers", None)
    configure(
        scheduler=arguments.scheduler,
        scheduler_file=arguments.scheduler_file,
        progress=not getattr(arguments, "json", False),
        **({"workers": workers} if workers is not None else {}),
    )


def _results_in_budget(spec_path: str, directory: str, *, route: bool = False) -> None:
    """Read DIR/gains.yaml against the spec's ranges and work budget before the
    gate's modules (python-control, seconds to import) load: bad input fails at once."""
    from tuner.results.gains import read_gains_file
    from tuner.spec.schema import load_spec

    spec = load_spec(spec_path)
    lengths = None
    if route:
        from tuner.spec.route import load_route, run_lengths_m

        lengths = run_lengths_m(spec, load_route(spec, spec_path))
    read_gains_file(Path(directory) / "gains.yaml", spec.controller.structure, spec=spec, run_lengths_m=lengths)


def _check(arguments: argparse.Namespace) -> int:
    from tuner.results.gains import another_spec
    from tuner.spec.schema import load_spec

    _curves_spec(arguments.spec, "check")
    gains_path = Path(arguments.directory) / "gains.yaml"
    if another_spec(gains_path, load_spec(arguments.spec).name, Path(arguments.spec)) is None:
        _results_in_budget(arguments.spec, arguments.directory)  # another spec's: run_check says so
    from tuner.cli.check import run_check

    _use_executor(arguments)
    return run_check(
        Path(arguments.spec),
        Path(arguments.directory),
        as_json=arguments.json,
        verbose=arguments.verbose,
        wide=arguments.wide,
    )


def _report(arguments: argparse.Namespace) -> int:
    from tuner.cli.report import run_report

    return run_report(Path(arguments.directory), arguments.spec, arguments.figure)


def _route(arguments: argparse.Namespace) -> int:
    _results_in_budget(arguments.spec, arguments.directory, route=True)
    from tuner.cli.route import run_route

    _use_executor(arguments)
    return run_route(Path(arguments.spec), Path(arguments.directory), as_json=arguments.json)


def _init(arguments: argparse.Namespace) -> int:
    from tuner.cli.init import run_init

    return run_init(arguments.path, force=arguments.force)


def _export(arguments: argparse.Namespace) -> int:
    from tuner.cli.export import run_export

    return run_export(Path(arguments.directory), arguments.format, allow_unverified=arguments.allow_unverified)


class _Parser(argparse.ArgumentParser):
    """argparse's parser, with its usage errors on one line like every other input error."""

    def error(self, message: str) -> typing.NoReturn:
        _print_error(f"{message} (see {self.prog} --help)")
        raise SystemExit(2)

    def _print_message(self, message: str, file: typing.Any = None) -> None:
        """As argparse's, but a closed stdout (``tuner --help | head``) is not ignored:
        the ``BrokenPipeError`` reaches :func:`main`, which ends with 141."""
        if message:
            (file or sys.stderr).write(message)


def _print_error(message: str) -> None:
    """``tuner: error: MESSAGE`` on one line of stderr, whatever the message holds."""
    line = clean(message, 2000)
    encoding = getattr(sys.stderr, "encoding", None) or "utf-8"
    sys.stderr.write(f"tuner: error: {line}\n".encode(encoding, "backslashreplace").decode(encoding))
    sys.stderr.flush()


def _scheduler_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--workers",
        metavar="N",
        help="local processes to fan out on (default: the spec's solver.workers for the "
        "starts, the machine's CPUs for the rest; 1 to 64)",
    )
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler", metavar="ADDRESS", help="Dask scheduler to run on (default: $DASK_SCHEDULER_ADDRESS, else local)"
    )
    where.add_argument("--scheduler-file", metavar="FILE", type=Path, help="run on the Dask scheduler of this file")


_Commands: typing.TypeAlias = "argparse._SubParsersAction[_Parser]"  # the subcommands' parser


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``tuner`` command."""
    parser = _Parser(
        prog="tuner",
        description="Tune and verify the feed-forward cascade PI steering controller of a tram.",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"tuner {__version__}")
    commands = parser.add_subparsers(dest="command", required=True)
    _add_init(commands)
    _add_analyze(commands)
    _add_tune(commands)
    _add_gates(commands)
    _add_report(commands)
    _add_export(commands)
    return parser


def _add_init(commands: _Commands) -> None:
    """``tuner init``: the template spec."""
    init = commands.add_parser("init", help="write a commented template spec (the paper's tram) to edit")
    init.add_argument("path", nargs="?", type=Path, default=None, help="the spec file to write (default: tram.yaml)")
    init.add_argument("--force", action="store_true", help="replace PATH when it exists")
    init.set_defaults(handler=_init)


def _add_analyze(commands: _Commands) -> None:
    """``tuner analyze``: the figures of given gains."""
    analyze = commands.add_parser("analyze", help="figures of given gains at every speed x curve")
    analyze.add_argument("spec", help="spec file (YAML)")
    analyze.add_argument("--gains", type=Path, help="gains file (gains.yaml); default: the spec's controller.gains")
    analyze.add_argument("--json", action="store_true", help="print one JSON document instead of the table")
    analyze.add_argument("--wide", action="store_true", help=_WIDE)
    analyze.add_argument(
        "--elasticity",
        metavar="KEY",
        help="instead of the figures: the lateral peak (phase mean) and Ms at KEY 1%% lower, nominal and 1%% "
        "higher, and their elasticities, as sensitivity.csv tabulates them (KEY: a gain, tau_s, "
        "sensor_offset_m, lever_m, wheelbase_m, speed_kmh, speed_kmh_scheduled)",
    )
    analyze.set_defaults(handler=_analyze)


def _add_tune(commands: _Commands) -> None:
    """``tuner tune``: the design."""
    tune = commands.add_parser("tune", help="tune the gains; writes DIR (default results/<name>/)")
    tune.add_argument("spec", help="spec file (YAML)")
    tune.add_argument("-o", "--output", type=Path, default=None, help="results directory")
    tune.add_argument("--force", action="store_true", help="replace DIR even when it holds the results of another spec")
    tune.add_argument("--wide", action="store_true", help=_WIDE)
    tune.add_argument(
        "--time-limit",
        metavar="SECONDS",
        help="wall-clock budget of the tune, in place of the spec's solver.time_limit_s (1 to 86400)",
    )
    _scheduler_options(tune)
    tune.set_defaults(handler=_tune)


def _add_gates(commands: _Commands) -> None:
    """``tuner check`` and ``tuner route``: the independent check, of a directory or of a route."""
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
        if name == "check":
            gate.add_argument(
                "--verbose", action="store_true", help="every point of every model, not only those at a limit"
            )
            gate.add_argument("--wide", action="store_true", help=_WIDE)
        gate.set_defaults(handler=handler)


def _add_report(commands: _Commands) -> None:
    """``tuner report``: the HTML report."""
    report = commands.add_parser("report", help="write DIR/report/index.html: the tuning report with its figures")
    report.add_argument("directory", help="results directory holding gains.yaml")
    report.add_argument("--spec", type=Path, default=None, help="spec file (default: specs/<spec_name>.yaml)")
    report.add_argument("--figure", default=None, help="redraw only this figure's PNG (its name on the page)")
    report.set_defaults(handler=_report)


def _add_export(commands: _Commands) -> None:
    """``tuner export``: the controller's files."""
    export = commands.add_parser("export", help="write the gain schedule for the controller")
    export.add_argument("directory", help="results directory holding gains.yaml")
    export.add_argument("--format", default="json,csv,c,st", help="comma-separated: json, csv, c, st")
    export.add_argument(
        "--allow-unverified",
        action="store_true",
        help="export gains whose verdict is not met, with that verdict written into every file",
    )
    export.set_defaults(handler=_export)


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    ``argv`` None: the process's own command line, run as the program, so Ctrl-C and
    SIGINT end it with ``tuner: interrupted`` and exit 130 (:mod:`tuner.cli.interrupt`);
    a list (a test, a wrapper) leaves the caller's SIGINT handling alone. A reader that
    closes the pipe ends the command quietly with 141.
    """
    if argv is None:
        install()
    show_library_logs()
    try:
        arguments = build_parser().parse_args(argv)  # --help and --version print here
    except BrokenPipeError:
        return quiet_broken_pipe()
    except SystemExit as leaving:
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            return quiet_broken_pipe()
        raise leaving from None
    try:
        _read_options(arguments)
        code = arguments.handler(arguments)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's flush at exit
        return code
    except TunerError as error:
        for line in getattr(error, "lines", ()) or (str(error),):
            _print_error(line)
        return 2
    except BrokenPipeError:
        return quiet_broken_pipe()
    finally:
        if argv is None:
            # the program ends here, its files written and closed: the interpreter's shutdown
            # need not walk the whole heap once more for cycles (a tune's: about a second)
            gc.freeze()


if __name__ == "__main__":
    sys.exit(main())
