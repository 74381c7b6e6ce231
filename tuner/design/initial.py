"""A stabilising first design from a sequence of convex problems (cvxpy + Clarabel).

The series controller ``C1 C2 = a0 + a1 I + a2 I^2`` (``I`` the discrete integrator,
``a0 = kp1 kp2``, ``a1 = kp1 ki2 + ki1 kp2``, ``a2 = ki1 ki2``) is linear in ``a``,
and so is the loop ``L = z^-d P C`` at each frequency. The robustness bound
``|1 + L| >= 1/Ms`` is not convex, but its linearisation about the current design,
``Re(conj(1 + L_k) (1 + L)) / |1 + L_k| >= 1/Ms``, is a half-plane inside it, so
each convex step stays feasible and stable (the convex-concave procedure of
Hast, Astrom, Bernhardsson and Boyd's PID design). Each step maximises the
double-integral gain ``a2`` (which sets the steady error of eq. 14), with the noise
gain bounded likewise and ``a1 >= 2 sqrt(a0 a2)`` (through its tangent) so ``C1 C2``
factors into two real PI blocks. F-PI uses ``C = kp + ki I`` the same way.
"""

from __future__ import annotations

import math

import numpy as np

from tuner.model.evaluate import bandwidths, design_plant, gain_vector
from tuner.model.loop import loop_model
from tuner.spec.schema import Discretization, Spec, Structure

__all__ = ["convex_initial_design", "convex_solver"]

_STEPS = 12


def _plant_response(spec: Spec, speed_kmh: float, omegas: np.ndarray) -> np.ndarray:
    """Sampled plant u -> y on the unit circle, the delay included, from the loop model."""
    mapped = loop_model(spec.controller).plant_response.map(omegas.size)
    real, imaginary = mapped(design_plant(spec, speed_kmh), omegas[None, :])
    return np.array(real).ravel() + 1j * np.array(imaginary).ravel()


def _integrator(spec: Spec, omegas: np.ndarray) -> np.ndarray:
    ts = spec.controller.sample_time_s
    z = np.exp(1j * omegas * ts)
    if spec.controller.discretization is Discretization.BACKWARD_EULER:
        return ts * z / (z - 1)
    return ts / 2 * (z + 1) / (z - 1)


def convex_solver():
    """cvxpy, imported on first use: 0.9 s that ``analyze``, ``check`` and ``export`` never
    need. ``tune`` calls it before its worker processes start, so that each inherits it."""
    import cvxpy

    return cvxpy


def convex_initial_design(spec: Spec) -> dict[str, float]:
    """Gains of a stabilising design robust at every speed of the spec."""
    cp = convex_solver()
    structure = spec.controller.structure
    omegas = np.logspace(-2, math.log10(math.pi / spec.controller.sample_time_s) - 0.01, 120)
    integrator = _integrator(spec, omegas)
    two_loops = structure is not Structure.F_PI
    basis = np.stack([np.ones_like(integrator), integrator] + ([integrator**2] if two_loops else []))
    plants = [_plant_response(spec, speed, omegas) for speed in spec.operating.speeds_kmh]
    limit_ms = spec.specs.max_sensitivity or 2.0
    limit_noise = spec.specs.max_noise_gain or 1e3

    coefficients = cp.Variable(basis.shape[0], nonneg=True)
    anchor = cp.Parameter(basis.shape[0], nonneg=True)
    tangent = cp.Parameter(2, nonneg=True)
    constraints = [coefficients <= 3 * anchor, coefficients >= anchor / 3]
    # Re(conj(u) (1 + X a)) with u the unit direction of 1 + L at the anchor: one
    # parameter vector and one matrix per speed keep the problem DPP.
    bases = [cp.Parameter(omegas.size) for _ in plants]
    slopes = [cp.Parameter((omegas.size, basis.shape[0])) for _ in plants]
    controller_real = cp.Constant(np.real(basis).T)
    controller_imag = cp.Constant(np.imag(basis).T)
    controller_abs = cp.norm(
        cp.vstack([(controller_real @ coefficients).T, (controller_imag @ coefficients).T]), axis=0
    )
    for index in range(len(plants)):
        projection = bases[index] + slopes[index] @ coefficients
        constraints.append(projection >= 1 / limit_ms)
        constraints.append(controller_abs <= limit_noise * projection)
    if two_loops:
        # a1 >= 2 sqrt(a0 a2) is not convex; its tangent at the anchor bounds
        # sqrt(a0 a2) from above, so this restriction implies it.
        constraints.append(coefficients[1] >= tangent[0] * coefficients[0] + tangent[1] * coefficients[2])
    problem = cp.Problem(cp.Maximize(coefficients[-1]), constraints)

    current = np.array([0.05, 0.05, 0.002]) if two_loops else np.array([0.05, 0.01])
    columns = [plant[:, None] * basis.T for plant in plants]
    for _ in range(_STEPS):
        anchor.value = current
        if two_loops:
            tangent.value = np.array([math.sqrt(current[2] / current[0]), math.sqrt(current[0] / current[2])])
        for index, matrix in enumerate(columns):
            point = 1 + matrix @ current
            unit = np.conj(point / np.abs(point))
            bases[index].value = np.real(unit)
            slopes[index].value = np.real(unit[:, None] * matrix)
        problem.solve(solver=cp.CLARABEL)
        if coefficients.value is None or problem.status not in ("optimal", "optimal_inaccurate"):
            break
        current = np.maximum(np.asarray(coefficients.value, float), 1e-6)
    return _factor(spec, current)


def _factor(spec: Spec, coefficients: np.ndarray) -> dict[str, float]:
    """Gains from the coefficients: the zeros split between the loops (the slower to
    the outer), and the proportional split chosen to centre the bandwidth ratio."""
    bounds = spec.gain_bounds()
    tau_f = {"tau_f_s": float(np.clip(1.0, *bounds["tau_f_s"]))} if "tau_f_s" in bounds else {}
    if spec.controller.structure is Structure.F_PI:
        return {"kp": float(coefficients[0]), "ki": float(coefficients[1]), **tau_f}
    a0, a1, a2 = coefficients
    root = math.sqrt(max(a1**2 - 4 * a0 * a2, 0.0))
    slow, fast = (a1 - root) / (2 * a0), (a1 + root) / (2 * a0)

    def split(kp2: float) -> dict[str, float]:
        kp1 = a0 / kp2
        gains = {"kp1": kp1, "ki1": max(slow, 1e-6) * kp1, "kp2": kp2, "ki2": fast * kp2, **tau_f}
        return {key: float(np.clip(value, *bounds[key])) for key, value in gains.items()}

    candidates = [split(math.sqrt(a0) * 2.0**k) for k in range(-4, 5)]
    if spec.specs.bandwidth_ratio is None:
        return candidates[len(candidates) // 2]
    return min(candidates, key=lambda gains: _ratio_miss(spec, gains))


def _ratio_miss(spec: Spec, gains: dict[str, float]) -> float:
    """How far (in log) the ratio at the lowest and highest speeds lies outside the
    window, then from its centre; unstable splits rank last."""
    assert spec.specs.bandwidth_ratio is not None  # ranked by the ratio: the spec sets its window
    low, high = (math.log(edge) for edge in spec.specs.bandwidth_ratio)
    model = loop_model(spec.controller)
    vector = gain_vector(model, gains)
    miss, spread = 0.0, 0.0
    for speed in (min(spec.operating.speeds_kmh), max(spec.operating.speeds_kmh)):
        inner, outer, radius = bandwidths(model, vector, design_plant(spec, speed), spec.specs.bandwidth_definition)
        ratio = inner / outer if inner is not None and outer > 0 else None
        if radius >= 1 or ratio is None or not math.isfinite(ratio) or ratio <= 0:
            return math.inf
        value = math.log(ratio)
        miss += max(0.0, low - value, value - high)
        spread += abs(value - (low + high) / 2)
    return miss + 1e-3 * spread
