"""The exported controller's law, written once in a small neutral notation.

:func:`law` is one period of :class:`~tuner.results.controller_reference.ReferenceController`
(docs/model.md, the exported controller) as statements; :func:`in_c` and :func:`in_st`
spell them in C99 and in IEC 61131-3 structured text (:mod:`tuner.results.controller_code`
writes the functions around them). :class:`ControllerDesign` is what the law needs
besides the gains.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from tuner.spec.schema import Discretization, Feedforward, Structure, Topology

__all__ = [
    "ControllerDesign",
    "SIGNALS",
    "FLOAT_ERROR_RELATIVE",
    "coefficients",
    "law",
    "spell",
    "in_c",
    "in_st",
    "controller_states",
    "local_names",
]


# the design model's signals (docs/model.md, the loop, tuner/model/loop.py): name, unit, meaning
SIGNALS = (
    ("Y", "m", "lateral sensor reading y, positive to the left"),
    ("BETA", "rad", "ideal rear-axle angle beta set by the track, the measured disturbance"),
    ("THETA", "rad", "wheelset angle theta (cascade only: the inner loop closes on it)"),
    ("U", "m", "actuator stroke command u (at rest the wheelset angle is u / L)"),
)

# the float build's largest stroke difference from the double design model, as a fraction
# of the largest stroke: measured by tests/results/test_controller_export.py's float test over its
# 7 s open-loop drive (every combination, and results/t2000's schedule; worst 5.3e-6),
# and stated in every header. Open loop, the integrators sum the rounding, so a longer
# drive without feedback grows it; in the closed loop the feedback corrects it.
FLOAT_ERROR_RELATIVE = 1e-5


@dataclass(frozen=True)
class ControllerDesign:
    """What the exported controller needs besides the gains.

    Parameters
    ----------
    structure, topology, discretization
        As the spec's ``controller`` section.
    sample_time_s
        Controller period Ts (s).
    delay_samples
        Computational delay d (periods).
    tau_ff_s, lever_ff_m
        The actuator model inside the feed-forward: time constant (s) and lever (m),
        the spec's nominal ``actuator.time_constant_s`` and ``vehicle.lever_m``.
    stroke_limit_m, stroke_rate_limit_m_s
        The command's stroke limit (m) and stroke-rate limit (m/s), the spec's
        ``actuator.stroke_limit_mm`` and ``actuator.stroke_rate_limit_mm_s``; ``None``:
        no limit of that kind, no clamp.
    """

    structure: Structure
    topology: Topology
    sample_time_s: float
    delay_samples: int
    discretization: Discretization
    tau_ff_s: float
    lever_ff_m: float
    stroke_limit_m: float | None = None
    stroke_rate_limit_m_s: float | None = None
    feedforward: Feedforward = Feedforward.TWO_DEGREE_OF_FREEDOM

    def __post_init__(self) -> None:
        if self.feedforward is Feedforward.REFERENCE and not (
            self.structure is Structure.F_PII and self.topology is Topology.CASCADE
        ):
            raise ValueError("feedforward: reference is the cascade F-PII's path only")

    @property
    def predicts_angle(self) -> bool:
        """The two-degree-of-freedom cascade F-PII: eq. 17 at the stroke, and the angle the
        actuator model predicts for that stroke on the inner loop's reference."""
        return (
            self.structure is Structure.F_PII and self.cascade and self.feedforward is Feedforward.TWO_DEGREE_OF_FREEDOM
        )

    @property
    def stroke_feedforward(self) -> bool:
        """The feed-forward's output adds to the stroke command (F-PI, series, the
        two-degree-of-freedom cascade), so the tracking subtracts it."""
        return self.has_feedforward and not (self.has_inner_loop and self.cascade and not self.predicts_angle)

    @property
    def model_decay(self) -> float:
        """``a = exp(-Ts / tau_ff)``: the sampled actuator model ``theta_k = a theta_k-1 + (1 - a) u_k-1 / L_ff``."""
        return math.exp(-self.sample_time_s / self.tau_ff_s)

    @property
    def has_inner_loop(self) -> bool:
        """PII and F-PII have two PI blocks; F-PI has one."""
        return self.structure is not Structure.F_PI

    @property
    def has_feedforward(self) -> bool:
        """F-PI and F-PII filter the measured ``beta``."""
        return self.structure is not Structure.PII

    @property
    def cascade(self) -> bool:
        """The inner loop closes on the sampled wheelset angle."""
        return self.topology is Topology.CASCADE

    @property
    def limited(self) -> bool:
        """A stroke or a stroke-rate limit clamps the command."""
        return self.stroke_limit_m is not None or self.stroke_rate_limit_m_s is not None

    def blocks(self) -> list[tuple[str, tuple[str, str, str, str]]]:
        """Each block's name and its ``(b1, b0, a1, a0)`` in the law's notation (:func:`law`)."""
        blocks = []
        if self.has_inner_loop:
            blocks.append(("outer", ("{g:kp1}", "{g:ki1}", "{r:1.0}", "{r:0.0}")))
            blocks.append(("inner", ("{g:kp2}", "{g:ki2}", "{r:1.0}", "{r:0.0}")))
        else:
            blocks.append(("outer", ("{g:kp}", "{g:ki}", "{r:1.0}", "{r:0.0}")))
        if self.has_feedforward:
            if self.cascade and not self.predicts_angle:
                blocks.append(("feedforward", ("{r:0.0}", "-{r:1.0}", "{g:tau_f_s}", "{r:1.0}")))
            else:
                blocks.append(
                    ("feedforward", ("-({c:LEVER_FF_M} * {c:TAU_FF_S})", "-{c:LEVER_FF_M}", "{g:tau_f_s}", "{r:1.0}"))
                )
        return blocks


# -- the law in the neutral notation ------------------------------------------------------
# A statement is ("set", target, value) or ("if", condition, [statements]). In the text:
# {x:name} a state of the controller, {b:block.coefficient} a block's coefficient,
# {g:key} a gain at the current speed, {c:NAME} the constant TUNER_NAME, {r:1.0} a
# literal; conditions join with " and " / " or ", and "!=" is "not equal".


def coefficients(design: ControllerDesign) -> list[tuple]:
    """``n1, n0, m1, m0`` of one block from ``b1, b0, a1, a0`` by the spec's method
    (:func:`tuner.results.controller_reference.discretise`)."""
    if design.discretization is Discretization.BACKWARD_EULER:
        return [
            ("set", "n1", "b1 + b0 * {c:SAMPLE_TIME_S}"),
            ("set", "n0", "-b1"),
            ("set", "m1", "a1 + a0 * {c:SAMPLE_TIME_S}"),
            ("set", "m0", "-a1"),
        ]
    return [
        ("set", "k", "{r:2.0} / {c:SAMPLE_TIME_S}"),
        ("set", "n1", "k * b1 + b0"),
        ("set", "n0", "b0 - k * b1"),
        ("set", "m1", "k * a1 + a0"),
        ("set", "m0", "a0 - k * a1"),
    ]


def _block(name: str, signal: str, value: str) -> list[tuple]:
    """``value = -p out + c1 in + c0 in_prev`` of block ``name``, then its states."""
    return [
        (
            "set",
            value,
            f"-{{b:{name}.pole}} * {{x:{name}_previous_out}} + {{b:{name}.current_gain}} * {signal}"
            f" + {{b:{name}.previous_gain}} * {{x:{name}_previous_in}}",
        ),
        ("set", f"{{x:{name}_previous_out}}", value),
        ("set", f"{{x:{name}_previous_in}}", signal),
    ]


def _limits(design: ControllerDesign) -> list[tuple]:
    """``limited`` and ``cut`` (+1 above, -1 below, 0 none) from ``command``; no limits: ``limited = command``."""
    if not design.limited:
        return [("set", "limited", "command")]
    statements: list[tuple] = []
    if design.stroke_limit_m is not None:
        statements += [("set", "upper", "{c:STROKE_LIMIT_M}"), ("set", "lower", "-{c:STROKE_LIMIT_M}")]
    if design.stroke_rate_limit_m_s is not None:
        statements.append(("set", "rate_step", "{c:STROKE_RATE_LIMIT_M_S} * {c:SAMPLE_TIME_S}"))
        if design.stroke_limit_m is not None:
            statements += [
                ("if", "{x:command_m} + rate_step < upper", [("set", "upper", "{x:command_m} + rate_step")]),
                ("if", "{x:command_m} - rate_step > lower", [("set", "lower", "{x:command_m} - rate_step")]),
            ]
        else:
            statements += [("set", "upper", "{x:command_m} + rate_step"), ("set", "lower", "{x:command_m} - rate_step")]
    return [
        *statements,
        ("set", "limited", "command"),
        ("set", "cut", "0"),
        ("if", "command > upper", [("set", "limited", "upper"), ("set", "cut", "1")]),
        ("if", "command < lower", [("set", "limited", "lower"), ("set", "cut", "-1")]),
    ]


def _predicted_angle(design: ControllerDesign) -> list[tuple]:
    """``predicted``: the actuator model's angle for the feed-forward's strokes applied so
    far (each ``d`` periods after it was computed), then the strokes' delay line moves on."""
    delay = design.delay_samples
    applied = "{x:stroke_delayed_0}" if delay else "shift"
    statements: list[tuple] = [
        (
            "set",
            "predicted",
            "{c:MODEL_DECAY} * {x:model_previous_out} + ({r:1.0} - {c:MODEL_DECAY}) / {c:LEVER_FF_M}"
            " * {x:model_previous_in}",
        ),
        ("set", "{x:model_previous_out}", "predicted"),
        ("set", "{x:model_previous_in}", applied),
    ]
    statements += [("set", f"{{x:stroke_delayed_{i}}}", f"{{x:stroke_delayed_{i + 1}}}") for i in range(delay - 1)]
    statements += [("set", f"{{x:stroke_delayed_{delay - 1}}}", "shift")] if delay else []
    return statements


def law(design: ControllerDesign) -> list[tuple]:
    """One period of :class:`~tuner.results.controller_reference.ReferenceController`."""
    statements: list[tuple] = [("set", "error", "{r:0.0} - y_m")]
    statements.append(
        (
            "set",
            "outer_value",
            "-{b:outer.pole} * {x:outer_previous_out} + {b:outer.current_gain} * error"
            " + {b:outer.previous_gain} * {x:outer_previous_in}",
        )
    )
    if design.has_inner_loop and design.limited:
        held = (
            "({x:cut} > 0 and outer_value > {x:outer_previous_out})"
            " or ({x:cut} < 0 and outer_value < {x:outer_previous_out})"
        )
        statements.append(("if", held, [("set", "outer_value", "{x:outer_previous_out}")]))
    statements += [("set", "{x:outer_previous_out}", "outer_value"), ("set", "{x:outer_previous_in}", "error")]
    if design.has_feedforward:
        statements += _block("feedforward", "beta_rad", "shift")
    if not design.has_inner_loop:
        statements.append(("set", "command", "outer_value + shift"))
        last, tracked = "outer", "limited - shift"
    elif design.predicts_angle:
        statements += _predicted_angle(design)
        statements += [
            ("set", "inner_signal", "outer_value + predicted - theta_rad"),
            *_block("inner", "inner_signal", "command"),
            ("set", "command", "command + shift"),
        ]
        last, tracked = "inner", "limited - shift"
    elif design.cascade:
        inner_signal = "outer_value + shift - theta_rad" if design.has_feedforward else "outer_value - theta_rad"
        statements += [("set", "inner_signal", inner_signal), *_block("inner", "inner_signal", "command")]
        last, tracked = "inner", "limited"
    else:
        statements += [("set", "inner_signal", "outer_value"), *_block("inner", "inner_signal", "command")]
        if design.has_feedforward:
            statements.append(("set", "command", "command + shift"))
        last, tracked = "inner", "limited - shift" if design.has_feedforward else "limited"
    statements += _limits(design)
    if design.limited:
        statements.append(("if", "cut != 0", [("set", f"{{x:{last}_previous_out}}", tracked)]))
        statements += [("set", "{x:command_m}", "limited"), ("set", "{x:cut}", "cut")]
    return statements


def spell(text: str, language: str) -> str:
    """The neutral notation in C (``"c"``) or structured text (``"st"``)."""
    if language == "c":
        text = re.sub(r"\{x:(\w+)\}", r"state->\1", text)
        text = re.sub(r"\{b:(\w+)\.(\w+)\}", r"\1.\2", text)
        text = re.sub(r"\{g:(\w+)\}", r"g.\1", text)
        text = re.sub(r"\{c:(\w+)\}", r"TUNER_R(TUNER_\1)", text)
        text = re.sub(r"\{r:([\d.]+)\}", r"TUNER_R(\1)", text)
        return text.replace(" and ", " && ").replace(" or ", " || ")
    text = re.sub(r"\{x:(\w+)\}", r"\1", text)
    text = re.sub(r"\{b:(\w+)\.(\w+)\}", r"\1_\2", text)
    text = re.sub(r"\{g:(\w+)\}", r"schedule.\1", text)
    text = re.sub(r"\{c:(\w+)\}", r"TUNER_\1", text)
    text = re.sub(r"\{r:([\d.]+)\}", r"\1", text)
    return text.replace(" and ", " AND ").replace(" or ", " OR ").replace("!=", "<>")


def in_c(statements: list[tuple], indent: str = "    ") -> list[str]:
    lines = []
    for kind, target, value in statements:
        if kind == "set":
            lines.append(f"{indent}{spell(target, 'c')} = {spell(value, 'c')};")
        else:
            lines += [f"{indent}if ({spell(target, 'c')}) {{", *in_c(value, indent + "    "), f"{indent}}}"]
    return lines


def in_st(statements: list[tuple], indent: str = "") -> list[str]:
    lines = []
    for kind, target, value in statements:
        if kind == "set":
            lines.append(f"{indent}{spell(target, 'st')} := {spell(value, 'st')};")
        else:
            lines += [f"{indent}IF {spell(target, 'st')} THEN", *in_st(value, indent + "    "), f"{indent}END_IF;"]
    return lines


def controller_states(design: ControllerDesign) -> list[tuple[str, str, str]]:
    """The controller's states besides the delay line: name, C type, meaning."""
    states = []
    for name, _ in design.blocks():
        states.append((f"{name}_previous_out", "tuner_real_t", f"the {name} block's previous output"))
        states.append((f"{name}_previous_in", "tuner_real_t", f"the {name} block's previous input"))
    if design.predicts_angle:
        states.append(("model_previous_out", "tuner_real_t", "the actuator model's previous angle, rad"))
        states.append(("model_previous_in", "tuner_real_t", "the feed-forward stroke the model last took, m"))
        states += [
            (f"stroke_delayed_{i}", "tuner_real_t", f"a feed-forward stroke {design.delay_samples - i} periods old, m")
            for i in range(design.delay_samples)
        ]
    if design.limited:
        states.append(("command_m", "tuner_real_t", "the previous limited command, m"))
        states.append(("cut", "int", "+1 / -1: the previous command was cut from above / below; 0: not cut"))
    return states


def local_names(design: ControllerDesign) -> list[str]:
    names = ["error", "outer_value", "command", "limited"]
    names += ["shift"] if design.has_feedforward else []
    names += ["inner_signal"] if design.has_inner_loop else []
    names += ["predicted"] if design.predicts_angle else []
    names += ["upper", "lower"] if design.limited else []
    names += ["rate_step"] if design.stroke_rate_limit_m_s is not None else []
    return names
