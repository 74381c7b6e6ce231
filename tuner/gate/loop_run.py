"""What one batch of the gate's runs shares, and the numbers of one run (tuner/gate/integrate.py).

:class:`LoopShape` is what every run of a batch has in common (how the blocks connect, the
delay, the substeps); :class:`LoopRun` is everything else, in SI units. Both are read by
:mod:`tuner.gate.controller` (the blocks and limits) and :mod:`tuner.gate.integrate`
(the plant and the stepping), and built by :mod:`tuner.gate.simulate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tuner.spec.schema import Structure, Topology

__all__ = ["LoopRun", "LoopShape"]


@dataclass(frozen=True)
class LoopShape:
    """What every run of one batch shares: how the blocks connect, the delay (samples)
    and the Runge-Kutta steps per controller period."""

    structure: Structure
    topology: Topology
    delay_samples: int
    substeps: int
    predicts_angle: bool = False  # the two-degree-of-freedom cascade's actuator model

    @property
    def blocks(self) -> tuple[str, ...]:
        """The controller's blocks, by name: ``outer`` always, ``inner`` with two PI
        blocks, ``feedforward`` unless the structure is PII, ``model`` (the actuator
        model predicting the feed-forward stroke's angle) in the two-degree-of-freedom cascade."""
        names: tuple[str, ...] = ("outer",) if self.structure is Structure.F_PI else ("outer", "inner")
        names = names if self.structure is Structure.PII else (*names, "feedforward")
        return (*names, "model") if self.predicts_angle else names


@dataclass(frozen=True)
class LoopRun:
    """The numbers of one run, in SI units.

    Attributes
    ----------
    blocks : dict
        Each block of :attr:`LoopShape.blocks`: its first-order difference equation
        ``out_k = -p out_k-1 + c1 in_k + c0 in_k-1`` as the floats ``(p, c1, c0)``.
    half_step_beta_rad : numpy.ndarray
        ``beta`` (rad) at every half Runge-Kutta step from ``t = 0``,
        ``2 * periods * substeps + 1`` values.
    measured_beta_rad : numpy.ndarray
        The controller's measured ``beta`` (rad) at each sample instant, one a period.
    noise_m : numpy.ndarray
        Added to each sampled reading (m), one value per period: its length is the run's.
    reference_m : float
        The reference ``r`` (m).
    speed_m_s : float
        The tram's speed V (m/s) in the kinematics.
    tau_s, lever_m, offset_m, gauge_m : float
        The plant's actuator time constant (s), lever L, sensor offset D and gauge (m).
    step_s : float
        One Runge-Kutta step (s): the sample time over ``substeps``.
    sample_time_s : float
        The controller's period Ts (s): the rate limit moves the command ``R Ts`` a period.
    stroke_limit_m : float
        The controller's stroke limit U (m) on its command; infinite: none.
    stroke_rate_limit_m_s : float
        The controller's command-rate limit R (m/s); infinite: none.
    divergence_m : float
        The run stops, diverged, when a sampled reading or the command exceeds it (m).
    nonlinear_sensor : bool
        The reading is eq. 1 (with the gauge) and ``dy_int/dt = V sin(theta + beta)``, not eq. 2.
    """

    blocks: dict[str, tuple[float, float, float]]
    half_step_beta_rad: np.ndarray
    measured_beta_rad: np.ndarray
    noise_m: np.ndarray
    reference_m: float
    speed_m_s: float
    tau_s: float
    lever_m: float
    offset_m: float
    gauge_m: float
    step_s: float
    sample_time_s: float
    stroke_limit_m: float
    stroke_rate_limit_m_s: float
    divergence_m: float
    nonlinear_sensor: bool
