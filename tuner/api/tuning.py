"""``tuner.tune``: design a spec's controller, decide its verdict, write its results directory.

The verdict is decided here, once, for the command line and for Python alike: a
design is ``met`` when the solver's answer meets every spec at every grid point with
the margin ``specs.min_margin_pct`` asks, its schedule (if any) holds at every
verified speed and plant, the robust stability screen finds every plant stable, no
concern of :func:`tuner.spec.trust.trust_reasons` stands and the time limit did not
stop the run. Each reason it is not met is one line of :attr:`Design.reasons`.

The time limit (``solver.time_limit_s``, ``time_limit``) bounds the whole call: the
design's searches end early enough to leave :func:`verdict_reserve_s` for the work the
verdict needs (the schedule's and the gate's verification, the stability screen, the
files), which always runs to its end. The parts the verdict does not need, the
sensitivities and the report, run with what is left of the budget
(:func:`tuner.runtime.deadline.call_within`); when it runs out first they are deferred:
:attr:`Design.deferred` and ``run.json`` say which, and ``tuner report DIR`` writes them.
"""

from __future__ import annotations

import functools
import math
import shlex
from dataclasses import dataclass, replace
from pathlib import Path

from tuner.api.specs import SpecLike, require_source, spec_of, with_solver
from tuner.core.atomic import check_output_directory, clean_stale, stage_directory
from tuner.core.errors import OutputError
from tuner.core.progress import Progress, ProgressCallback, quiet
from tuner.core.version import __version__
from tuner.design.gains_files import diagnosis_markdown, gains_record, run_json, schedule_verification_csv
from tuner.design.pipeline import STAGES, SpeedDiagnosis, diagnose
from tuner.design.pipeline import tune as design_tune
from tuner.design.result import TuneResult
from tuner.design.schedule import tuned_at_bounds
from tuner.design.sensitivity import sensitivity_table
from tuner.design.sensitivity_files import METHOD
from tuner.design.stability import StabilityScreen, robust_stability, tune_verdict
from tuner.model.speed_change import evaluate_speed_changes
from tuner.results.figures_file import evaluation_json, speed_change_entries
from tuner.results.gains import another_spec, gains_yaml
from tuner.results.interpolation import interpolate
from tuner.results.sensitivity_file import sensitivity_csv, sensitivity_markdown
from tuner.runtime.deadline import call_within, command_remaining_s, reserve, time_budget
from tuner.runtime.processes import RecordedWarning, recorded_warnings
from tuner.spec.schema import Spec, spec_sha256
from tuner.spec.verdicts import Evaluation, spec_margins

__all__ = [
    "Deferred",
    "Design",
    "Failure",
    "design_sensitivities",
    "tune",
    "tune_stages",
    "verdict_reserve_s",
    "warning_notes",
]

# the report's modules (python-control, matplotlib), needed only at the end: imported on a
# thread while the design runs (tuner.runtime.preload), not before it
_REPORT_MODULES = (
    "tuner.report.page",
    *(
        f"tuner.report.plots.{name}"
        for name in ("time_history", "speed_change", "loop_shapes", "bode", "heatmaps", "schedule", "robustness")
    ),
)
VERDICT, SENSITIVITIES, DIAGNOSIS, REPORT = "the verdict", "the sensitivities", STAGES["diagnosis"], "the report"


def tune_stages(spec: Spec) -> list[str | tuple[str, ...]]:
    """The stages :func:`tune` reports for ``spec``, in order (the names of its
    :class:`~tuner.core.progress.Progress` events): the one gain set, or the breakpoints
    alone and the schedule; the box search with a worst-case robustness box; the
    schedule's verification; the gate's models; the verdict; the sensitivities of a met design or the
    diagnosis of one that is not (one entry, either name); the report."""
    scheduled = spec.operating.schedule_step_kmh is not None
    stages: list[str | tuple[str, ...]] = (
        [STAGES["breakpoints"], STAGES["schedule"]] if scheduled else [STAGES["single"]]
    )
    if spec.robustness is not None and spec.robustness.tune == "worst_case":
        stages.append(STAGES["box"])
    if scheduled:
        stages.append(STAGES["verification"])
    return [*stages, STAGES["gate"], VERDICT, (SENSITIVITIES, DIAGNOSIS), REPORT]


@dataclass(frozen=True)
class Failure:
    """One place a design falls short: where, the specs that fail there, the worst margin.

    ``margin`` is relative to the limit (-0.1: 10% past it); ``where`` reads like
    ``18 km/h on R = 50 m`` or ``17.4 km/h (nominal)``.
    """

    where: str
    specs: tuple[str, ...]
    margin: float

    def describe(self) -> str:
        return f"{self.where}: {', '.join(self.specs)} ({100 * self.margin:+.3g}%)"


@dataclass(frozen=True)
class Deferred:
    """A part of the tune the time limit left for later: ``part`` (``"the sensitivities"``
    or ``"the report"``) and ``command``, what produces it afterwards."""

    part: str
    command: str

    def as_dict(self) -> dict[str, str]:
        return {"part": self.part, "command": self.command}


@dataclass(frozen=True)
class Design:
    """A tuned design and its verdict, as :func:`tune` returns it.

    Attributes
    ----------
    spec : Spec
        The spec tuned (with the time limit and workers of the call).
    result : TuneResult
        The design stage's answer: gains, figures, solver record, schedule, box.
    met : bool
        The verdict: every spec holds (the module's docstring says exactly when).
    reasons : tuple of str
        Why it is not met, one line each; empty when met.
    stability : StabilityScreen
        The robust stability screen of the gains.
    speed_changes : tuple
        The figures of each ``track.speed_changes`` run (design model; recorded, not gating).
    at_bounds : tuple
        The gains that ended within 5% of a bound of the search box (``describe()`` each).
    diagnosis : tuple of SpeedDiagnosis
        Per speed, whether it alone can meet every spec (a design not met by the solver).
    warnings : tuple of RecordedWarning
        The library warnings raised while tuning (recorded in gains.yaml).
    directory : Path, optional
        The results directory written, when :func:`tune` was given ``out``.
    report : Path, optional
        Its ``report/index.html``.
    files : tuple of str
        The names of the files written in ``directory`` besides the report.
    deferred : tuple of Deferred
        The parts the time limit left for later, and the command that produces each.
    """

    spec: Spec
    result: TuneResult
    met: bool
    reasons: tuple[str, ...]
    stability: StabilityScreen
    speed_changes: tuple = ()
    at_bounds: tuple = ()
    diagnosis: tuple[SpeedDiagnosis, ...] = ()
    sensitivities: list | None = None
    warnings: tuple[RecordedWarning, ...] = ()
    directory: Path | None = None
    report: Path | None = None
    files: tuple[str, ...] = ()
    deferred: tuple[Deferred, ...] = ()

    @property
    def verdict(self) -> str:
        """``met`` or ``not met``."""
        return "met" if self.met else "not met"

    @property
    def gains(self) -> dict[str, float]:
        """The gain set, or the schedule's gains at the highest grid speed."""
        return dict(self.result.gains)

    @property
    def schedule(self) -> tuple[dict[str, float], ...] | None:
        """The schedule's breakpoint rows (``speed_kmh`` and the gains), or None for one gain set."""
        schedule = self.result.schedule
        return None if schedule is None else tuple(dict(row) for row in schedule.rows)

    @property
    def figures(self) -> Evaluation:
        """The figures at every grid point with the gains the controller runs there (nominal plant)."""
        return self.result.evaluation

    @property
    def stopped(self) -> str | None:
        """The stage the time limit stopped, or None."""
        return self.result.stopped

    @property
    def smallest_margin(self):
        """The tightest margin (``margin``, ``spec``, ``where``; ``describe()``), or None."""
        return self.result.smallest_margin

    @property
    def diagnosis_path(self) -> Path | None:
        """``DIR/diagnosis.md`` of a design not met that was written to a directory."""
        return None if self.met or self.directory is None else self.directory / "diagnosis.md"

    def failures(self) -> list[Failure]:
        """Every place the design falls short, the worst first: the grid's points, then
        the schedule's verified speeds and plants."""
        found = []
        for point in self.result.evaluation.points:
            margins = {name: margin for name, margin in spec_margins(self.spec, point).items() if margin < 0}
            if margins:
                where = f"{point.speed_kmh:g} km/h on R = {point.radius_m:g} m"
                found.append(Failure(where, tuple(margins), min(margins.values())))
        schedule = self.result.schedule
        for verdict in schedule.verdicts if schedule is not None else ():
            if not verdict.passed and not verdict.breakpoint:
                where = f"{verdict.speed_kmh:.4g} km/h ({verdict.model.label()})"
                found.append(Failure(where, tuple(verdict.failing), verdict.worst_margin))
        return sorted(found, key=lambda failure: failure.margin)


def warning_notes(warnings: tuple[RecordedWarning, ...]) -> list[str]:
    """One line per kind of library warning of a tune, saying what it means for the design."""
    notes, others = [], 0
    for warning in warnings:
        if "Solution may be inaccurate" in warning.message and warning.source.startswith("tuner/design/initial.py"):
            times = f"{warning.count} times" if warning.count > 1 else "once"
            notes.append(
                f"cvxpy: the convex start design (tuner.design.initial) was solved only to reduced accuracy {times}; "
                "it places IPOPT's first start and nothing else, and the answer counts only as its own figures "
                "verify it, so the design does not depend on it (gains.yaml, warnings:)"
            )
        else:
            others += warning.count
    if others:
        notes.append(f"{others} library warnings while tuning, recorded in gains.yaml (warnings:)")
    return notes


def _verdict(spec: Spec, result: TuneResult, screen: StabilityScreen) -> tuple[bool, list[str]]:
    schedule = result.schedule
    solver_met = result.status.met and math.isfinite(result.objective)
    met, reasons = tune_verdict(solver_met, None if schedule is None else schedule.passed, screen, result.concerns)
    if result.stopped is not None:
        reasons.insert(
            0,
            f"time limit: the {spec.solver.time_limit_s:g} s of solver.time_limit_s (or --time-limit) ran out "
            f"before {result.stopped}; the answer is the best design so far",
        )
        met = False
    return met, reasons


def _prepare(spec: Spec, path: Path | None, out: str | Path | None, force: bool) -> tuple[Path, Path] | None:
    """The results directory to write and the spec's file, checked before the tune
    (nothing written yet); None without ``out``."""
    if out is None:
        return None
    source = require_source(spec, path, "writing a results directory")
    directory = check_output_directory(Path(out))
    other = another_spec(directory / "gains.yaml", spec.name, source)
    if other is not None and not force:
        raise OutputError(f"-o: {out} holds {other}; pass --force to replace them")
    return directory, source


def tune(
    spec: SpecLike,
    out: str | Path | None = None,
    time_limit: float | None = None,
    progress: ProgressCallback | None = None,
    *,
    workers: int | None = None,
    force: bool = False,
) -> Design:
    """Tune ``spec`` (a spec or its file's path) and decide the verdict.

    Parameters
    ----------
    spec : Spec or path
        The spec; a results directory needs its file (a path, or a spec from
        :func:`tuner.load_spec`).
    out : path, optional
        The results directory to write (``tuner tune -o``): gains.yaml, run.json,
        figures.json, the report, and the sensitivities of a met design or
        diagnosis.md of one that is not. Written atomically once the tune ends; checked
        before it starts. None: nothing is written.
    time_limit : float, optional
        The wall-clock budget in seconds, in place of ``solver.time_limit_s``.
    progress : callable, optional
        Called with a :class:`~tuner.core.progress.Progress` event (stage, fraction,
        message) as the run goes; the stages are :func:`tune_stages`.
    workers : int, optional
        Processes for the starts, in place of ``solver.workers``.
    force : bool
        Replace ``out`` even when it holds the results of another spec.

    Returns
    -------
    Design
        The gains, the verdict and why not, the figures, and what was written.

    Raises
    ------
    TunerError
        Bad input: the spec, an option or the output directory (nothing written).
    """
    spec, path = spec_of(spec)
    spec = with_solver(spec, time_limit_s=time_limit, workers=workers)
    target = _prepare(spec, path, out, force)
    report = progress or quiet
    with time_budget(spec.solver.time_limit_s):
        with recorded_warnings() as caught:  # filled when the block ends
            with reserve(verdict_reserve_s(spec)):
                result = design_tune(spec, progress=report, preload=_REPORT_MODULES if target is not None else ())
            design = _judged(spec, result, _later_command(spec, path, target), report)
        design = replace(design, warnings=tuple(caught))
        if target is None:
            return design
        return _write(design, target[1], target[0], report)


def _judged(spec: Spec, result: TuneResult, later: str, report: ProgressCallback) -> Design:
    """The verdict of the design stage's ``result``: the robust stability screen, the
    speed changes (recorded), and the sensitivities of a met design (deferred, with the
    command ``later``, when the time left is too short) or the diagnosis of one not met."""
    schedule = result.schedule
    report(Progress(VERDICT, "the robust stability screen"))
    screen = robust_stability(spec, result.gains, schedule.rows if schedule is not None else None)
    met, reasons = _verdict(spec, result, screen)
    if spec.track.speed_changes:
        report(Progress(VERDICT, "the speed changes through a curve (design model)"))
    speed_changes = evaluate_speed_changes(spec, result.gains, _rows(result))  # not held by the NLP: recorded
    table, speeds, deferred = None, [], []
    if met:
        report(Progress(SENSITIVITIES, "d(figure)/d(parameter) at every grid point"))
        done, table = call_within(command_remaining_s() - _FILES_S, design_sensitivities, spec, result)
        if not done:
            deferred.append(Deferred(SENSITIVITIES, later))
    elif not (result.status.met and math.isfinite(result.objective)):
        with reserve(_FILES_S):
            speeds = diagnose(spec, result, progress=report)
    return Design(
        spec=spec,
        result=result,
        met=met,
        reasons=tuple(reasons),
        stability=screen,
        speed_changes=tuple(speed_changes),
        at_bounds=tuple(tuned_at_bounds(spec, result)),
        diagnosis=tuple(speeds),
        sensitivities=table,
        deferred=tuple(deferred),
    )


def _rows(result: TuneResult) -> list[dict[str, float]]:
    """The schedule's rows, or the one gain set as a row of speed 0."""
    schedule = result.schedule
    return list(schedule.rows) if schedule is not None else [{"speed_kmh": 0.0, **result.gains}]


_FILES_S = 1.0  # the seconds the tune keeps for writing its files once the verdict is known


def verdict_reserve_s(spec: Spec) -> float:
    """The seconds of the budget the design's searches leave to the work the verdict
    needs after them: the last verification of the schedule, the gate's models, the
    stability screen and the files (the parts the verdict does not need run with what
    is left, or are deferred).

    The verification's cost is its count of runs, each through every curve: the
    verification speeds times the plant models (the design's, and the gate's harsh one
    and the box's corners), at :data:`_RUN_S` each, over ``solver.workers`` processes. The
    reserve is that, but at most :data:`_MOST_RESERVED` of the budget, so the searches
    always get a share; past it the verification runs to its end beyond the budget."""
    from tuner.design.gate_models import gate_models, verification_speeds
    from tuner.design.pipeline import design_models
    from tuner.model.scenarios import ScenarioSet

    breakpoints = (
        ScenarioSet.schedule_of_spec(spec).breakpoints_kmh
        if spec.operating.schedule_step_kmh is not None
        else [max(spec.operating.speeds_kmh)]
    )
    speeds = len(verification_speeds(spec, breakpoints))
    models = (len(design_models(spec)) if len(breakpoints) > 1 else 0) + len(gate_models(spec, len(breakpoints) == 1))
    runs = speeds * models * len(spec.track.curves)
    seconds = _FILES_S + runs * _RUN_S * _run_length_s(spec) / max(1, spec.solver.workers)
    return min(seconds, _MOST_RESERVED * spec.solver.time_limit_s)


# seconds of verification per second of simulated run, per run (a plant model at a speed
# through a curve): t2000's schedule (67 speeds x 17 models x 3 curves, runs of 21-28 s)
# verified in 40 s and its gate's models in 24 s on one process of a 2-core machine at
# load 10, 0.49 and 0.30 ms; the larger, so a quiet machine keeps a wide margin
_RUN_S = 5e-4
_MOST_RESERVED = 0.5


def _run_length_s(spec: Spec) -> float:
    """The longest run of the grid (s of simulated time): the slowest speed through the longest curve."""
    from tuner.model.track import run_duration_s

    slowest = min(spec.operating.speeds_kmh)
    return max(run_duration_s(spec, slowest, curve) for curve in spec.track.curves)


def design_sensitivities(spec: Spec, result: TuneResult) -> list:
    """The sensitivity table of a tuned design (``sensitivity.csv``): at every grid point,
    with the schedule's gains there or the one gain set."""
    schedule = result.schedule
    table = sensitivity_table(spec, schedule=schedule.rows) if schedule is not None else None
    return table if table is not None else sensitivity_table(spec, result.gains)


def _later_command(spec: Spec, path: Path | None, target: tuple[Path, Path] | None) -> str:
    """What produces a deferred part afterwards: ``tuner report DIR --spec SPEC`` for a
    results directory, else :func:`design_sensitivities` in Python."""
    if target is None:
        return "tuner.api.tuning.design_sensitivities(design.spec, design.result)"
    return shlex.join(["tuner", "report", str(target[0]), "--spec", str(target[1])])


def _files(design: Design, spec_path: Path) -> dict[str, str]:
    """Every file of the results directory but the report, by name."""
    spec, result = design.spec, design.result
    rows = _rows(result)
    warnings = [warning.as_dict() for warning in design.warnings]
    digest = spec_sha256(spec_path)
    verdict = (design.met, list(design.reasons))
    files = {
        "gains.yaml": gains_yaml(
            gains_record(
                spec, digest, result, __version__, verdict, warnings, str(spec_path), stability=design.stability
            )
        ),
        "run.json": run_json(result, __version__, [part.as_dict() for part in design.deferred]),
    }
    if result.schedule is not None:
        files["schedule_verification.csv"] = schedule_verification_csv(result.schedule)
    if design.sensitivities is not None:
        files["sensitivity.csv"] = sensitivity_csv(design.sensitivities)
        files["sensitivity.md"] = sensitivity_markdown(design.sensitivities, spec, METHOD)
    extra = {"gains": result.gains, "status": result.status.value, "objective": result.objective}
    extra["speed_changes"] = speed_change_entries(list(design.speed_changes), rows)  # tuner check compares
    point_gains = [
        interpolate(result.schedule.rows, point.speed_kmh) if result.schedule is not None else result.gains
        for point in result.evaluation.points
    ]  # the gains each grid point runs, as tuner.design.pipeline.grid_evaluation computed its figures with
    files["figures.json"] = evaluation_json(result.evaluation, extra, point_gains) + "\n"
    if not design.met:
        files["diagnosis.md"] = diagnosis_markdown(spec, result, design.diagnosis, design.reasons)
    return files


def _write(design: Design, spec_path: Path, directory: Path, report: ProgressCallback) -> Design:
    files = _files(design, spec_path)
    deferred = list(design.deferred)
    with stage_directory(directory) as staging:
        for name, text in files.items():
            (staging / name).write_text(text, encoding="utf-8")
        report(Progress(REPORT, "writing the report"))
        from tuner.report.page import write_report  # imported while the tune ran (_REPORT_MODULES)

        written = functools.partial(write_report, shown_as=directory)
        done, page = call_within(command_remaining_s(), written, staging, design.spec, spec_path)
        if not done:  # what the stopped report left beside its folder goes; run.json says what to run
            clean_stale(staging / "report")
            deferred.append(Deferred(REPORT, _later_command(design.spec, spec_path, (directory, spec_path))))
            files["run.json"] = run_json(design.result, __version__, [part.as_dict() for part in deferred])
            (staging / "run.json").write_text(files["run.json"], encoding="utf-8")
    shown = None if page is None else directory / page.relative_to(staging)
    return replace(design, directory=directory, report=shown, files=tuple(files), deferred=tuple(deferred))
