"""The best known answer of a one-gain-set spec: scipy's differential evolution
over the log-gains, polished by Nelder-Mead, every evaluation by the figures code.

The problem is the tune's: minimise the worst lateral peak (mm) over the spec's grid
subject to every gating spec at every grid point, both as :func:`tuner.figures.evaluate`
computes them (:func:`tuner.figures.spec_margins` gives each spec's relative margin).
The objective both methods minimise is the worst lateral peak plus ``PENALTY`` (1e3)
times the summed negative margins over every point (an exact penalty: a relative margin
costs far more than it could buy in millimetres), ``1e5 (1 + spectral radius)`` when the
loop is unstable. Whatever the penalty lets through, the answer is the best point that
passes every spec by the figures code, over all evaluations of both methods.

Differential evolution: population 15 per dimension, ``--maxiter`` generations (its
evaluations are capped by that) or ``--de-seconds`` of wall time, seed ``--seed``, no L-BFGS-B polish, one process.
Nelder-Mead (adaptive) starts from differential evolution's best and from every
``--start`` given (``gains.yaml`` of a tune), ``--polish-evaluations`` each; with
``--maxiter 0`` only from those.

Run with the tree whose figures code judges on ``PYTHONPATH``::

    PYTHONPATH=/path/to/tree python benchmarks/de_nelder_mead.py --maxiter 60 -o /tmp/best.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import differential_evolution, minimize

try:  # the package layout by stage
    from tuner.model.evaluate import evaluate
    from tuner.spec.schema import Spec, load_spec
    from tuner.spec.verdicts import spec_margins
except ImportError:  # a tree before it (the old design core, for the before/after table)
    from tuner.figures import evaluate, spec_margins

    from tuner.spec import Spec, load_spec

__all__ = ["Objective", "main"]

PENALTY = 1e3
SPEC = Path(__file__).resolve().parent / "specs" / "one_gain_set.yaml"


class Objective:
    """The penalised worst lateral peak (mm) of log-gains, judged by the figures code;
    it keeps the best point that passes every spec."""

    def __init__(self, spec: Spec):
        self.spec, self.keys = spec, list(spec.controller.gain_keys)
        self.evaluations, self.best_feasible, self.best_peak = 0, None, math.inf
        self.clock = time.perf_counter()

    def gains(self, log_gains: np.ndarray) -> dict[str, float]:
        return dict(zip(self.keys, np.exp(log_gains).tolist(), strict=True))

    def __call__(self, log_gains: np.ndarray) -> float:
        self.evaluations += 1
        gains = self.gains(log_gains)
        try:
            judged = evaluate(self.spec, gains)
        except (ArithmeticError, ValueError, np.linalg.LinAlgError):
            return 1e6
        radius = max(point.spectral_radius for point in judged.points)
        if not radius < 1:
            return 1e5 * (1 + radius) if math.isfinite(radius) else 1e6
        violation = sum(
            max(-margin, 0.0) for point in judged.points for margin in spec_margins(self.spec, point).values()
        )
        peak = judged.worst_point.lateral_peak_mm
        if not (math.isfinite(peak) and math.isfinite(violation)):
            return 1e6
        if judged.passed and peak < self.best_peak:
            self.best_peak, self.best_feasible = peak, gains
        return peak + PENALTY * violation


def _verdict(spec: Spec, gains: dict[str, float]) -> dict[str, object]:
    """Worst lateral peak, pass, and every failing spec with its worst relative margin."""
    judged = evaluate(spec, gains)
    worst: dict[str, float] = {}
    for point in judged.points:
        for name, margin in spec_margins(spec, point).items():
            worst[name] = min(worst.get(name, math.inf), margin)
    return {
        "gains": gains,
        "worst_lateral_peak_mm": judged.worst_point.lateral_peak_mm,
        "passed": judged.passed,
        "violations": {name: margin for name, margin in worst.items() if margin < 0},
        "smallest_margins": dict(sorted(worst.items(), key=lambda item: item[1])[:3]),
    }


def _start(path: Path, keys: list[str]) -> np.ndarray:
    gains = yaml.safe_load(path.read_text())["gains"]
    return np.log([float(gains[key]) for key in keys])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--spec", type=Path, default=SPEC)
    parser.add_argument("--maxiter", type=int, default=60, help="DE generations (75 evaluations each); 0: no DE")
    parser.add_argument("--popsize", type=int, default=15)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--de-seconds", type=float, default=math.inf, help="stop DE after the generation past this")
    parser.add_argument("--polish-evaluations", type=int, default=1500, help="Nelder-Mead evaluations per start")
    parser.add_argument("--start", type=Path, action="append", default=[], help="gains.yaml to polish from too")
    parser.add_argument("-o", "--output", type=Path, help="write the answer as JSON here")
    options = parser.parse_args(argv)
    spec = load_spec(options.spec)
    objective = Objective(spec)
    bounds = [tuple(np.log(spec.gain_bounds()[key])) for key in objective.keys]

    def report(intermediate_result) -> bool:  # the name scipy passes an OptimizeResult to
        print(
            f"DE generation {intermediate_result.nit:3d}: best {intermediate_result.fun:.6g}, best feasible "
            f"{objective.best_peak:.6g} mm, {objective.evaluations} evaluations, "
            f"{time.perf_counter() - objective.clock:.0f} s",
            flush=True,
        )
        return time.perf_counter() - objective.clock > options.de_seconds  # True stops DE

    starts, de_result = [], {}
    if options.maxiter > 0:
        evolved = differential_evolution(
            objective, bounds, maxiter=options.maxiter, popsize=options.popsize, rng=options.seed,
            polish=False, callback=report,
        )  # fmt: skip
        de_seconds, de_evaluations = time.perf_counter() - objective.clock, objective.evaluations
        print(f"DE: {evolved.message}; {evolved.fun:.6g} after {de_evaluations} evaluations, {de_seconds:.0f} s")
        de_answer = objective.best_feasible or objective.gains(evolved.x)
        de_result = {"evaluations": de_evaluations, "seconds": de_seconds, **_verdict(spec, de_answer)}
        starts.append(("differential evolution", evolved.x))
    starts += [(str(path), _start(path, objective.keys)) for path in options.start]
    polished = []
    for name, x0 in starts:
        before = objective.evaluations
        found = minimize(
            objective, x0, method="Nelder-Mead", bounds=bounds,
            options={"maxfev": options.polish_evaluations, "xatol": 1e-7, "fatol": 1e-7, "adaptive": True},
        )  # fmt: skip
        print(f"Nelder-Mead from {name}: {found.fun:.6g} after {objective.evaluations - before} evaluations")
        polished.append({"start": name, "penalised": float(found.fun), **_verdict(spec, objective.gains(found.x))})
    answer = objective.best_feasible or min(polished, key=lambda item: item["penalised"])["gains"]
    result = {
        "spec": str(options.spec),
        "method": (
            f"differential evolution (popsize {options.popsize}, at most {options.maxiter} generations and "
            f"{options.de_seconds:g} s, seed {options.seed}, "
            f"no polish) then Nelder-Mead (adaptive, {options.polish_evaluations} evaluations per start), "
            "every evaluation by tuner.figures.evaluate"
        ),
        "evaluations": objective.evaluations,
        "seconds": time.perf_counter() - objective.clock,
        "de": de_result,
        "polished": polished,
        "answer": _verdict(spec, answer),
    }
    text = json.dumps(result, indent=2)
    print(text)
    if options.output:
        options.output.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
