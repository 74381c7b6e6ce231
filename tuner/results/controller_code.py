"""The exported controller of a schedule: C99 and IEC 61131-3 structured text.

Both write out, operation for operation, :class:`~tuner.results.controller_reference.ReferenceController`
(docs/model.md, the exported controller), so a caller that feeds them the samples the
design model feeds its controller gets the stroke the reference computes, to rounding;
without limits that is the stroke of the design model (:mod:`tuner.model.loop`):

- every block is a first-order ``(b1 s + b0) / (a1 s + a0)`` discretised by backward
  Euler or Tustin into ``out_k = -p out_{k-1} + c1 in_k + c0 in_{k-1}`` with the gains
  of the current speed; the state is the previous output and input, so a change of
  the gains at a constant input moves no output (bumpless);
- the outer PI acts on ``e = r - y`` with ``r = 0``;
- ``series``: ``u = C2(C1(e))`` plus the feed-forward ``-L_ff (tau_ff s + 1) /
  (tau_f s + 1)`` on ``beta``; ``cascade``: ``theta_ref = C1(e)`` minus ``beta``
  through ``1 / (tau_f s + 1)``, ``u = C2(theta_ref - theta)``; F-PI: ``u = C(e)``
  plus the feed-forward;
- the command is held within the stroke limit and within one period's rate step of
  the previous command; a cut command sets the last block's output to the one that
  gives the limited command (tracking), and a first block holds its output while the
  previous command was cut in the direction it moves (conditional integration);
- the computational delay of ``d`` samples lives in the controller: the command
  computed from the samples of period ``k`` is returned ``d`` calls later, and the
  caller writes what ``step`` returns to the actuator at once.

The law is written once (:func:`_law`) in a small neutral notation that
:func:`_in_c` and :func:`_in_st` spell in each language.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from tuner.spec.schema import Discretization, Structure, Topology

__all__ = ["ControllerDesign", "controller_c", "controller_structured_text", "SIGNALS", "FLOAT_ERROR_RELATIVE"]

# the design model's signals (docs/model.md, the loop, tuner/model/loop.py): name, unit, meaning
SIGNALS = (
    ("Y", "m", "lateral sensor reading y, positive to the left"),
    ("BETA", "rad", "ideal rear-axle angle beta set by the track, the measured disturbance"),
    ("THETA", "rad", "wheelset angle theta (cascade only: the inner loop closes on it)"),
    ("U", "m", "actuator stroke command u (at rest the wheelset angle is u / L)"),
)

# the float build's largest stroke difference from the double design model, as a fraction
# of the largest stroke: measured by tests/test_export_controller.py's float test over its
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
        """Each block's name and its ``(b1, b0, a1, a0)`` in the law's notation (:func:`_law`)."""
        blocks = []
        if self.has_inner_loop:
            blocks.append(("outer", ("{g:kp1}", "{g:ki1}", "{r:1.0}", "{r:0.0}")))
            blocks.append(("inner", ("{g:kp2}", "{g:ki2}", "{r:1.0}", "{r:0.0}")))
        else:
            blocks.append(("outer", ("{g:kp}", "{g:ki}", "{r:1.0}", "{r:0.0}")))
        if self.has_feedforward:
            if self.cascade:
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


def _coefficients(design: ControllerDesign) -> list[tuple]:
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
    law: list[tuple] = []
    if design.stroke_limit_m is not None:
        law += [("set", "upper", "{c:STROKE_LIMIT_M}"), ("set", "lower", "-{c:STROKE_LIMIT_M}")]
    if design.stroke_rate_limit_m_s is not None:
        law.append(("set", "rate_step", "{c:STROKE_RATE_LIMIT_M_S} * {c:SAMPLE_TIME_S}"))
        if design.stroke_limit_m is not None:
            law += [
                ("if", "{x:command_m} + rate_step < upper", [("set", "upper", "{x:command_m} + rate_step")]),
                ("if", "{x:command_m} - rate_step > lower", [("set", "lower", "{x:command_m} - rate_step")]),
            ]
        else:
            law += [("set", "upper", "{x:command_m} + rate_step"), ("set", "lower", "{x:command_m} - rate_step")]
    return [
        *law,
        ("set", "limited", "command"),
        ("set", "cut", "0"),
        ("if", "command > upper", [("set", "limited", "upper"), ("set", "cut", "1")]),
        ("if", "command < lower", [("set", "limited", "lower"), ("set", "cut", "-1")]),
    ]


def _law(design: ControllerDesign) -> list[tuple]:
    """One period of :class:`~tuner.results.controller_reference.ReferenceController`."""
    law: list[tuple] = [("set", "error", "{r:0.0} - y_m")]
    law.append(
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
        law.append(("if", held, [("set", "outer_value", "{x:outer_previous_out}")]))
    law += [("set", "{x:outer_previous_out}", "outer_value"), ("set", "{x:outer_previous_in}", "error")]
    if design.has_feedforward:
        law += _block("feedforward", "beta_rad", "shift")
    if not design.has_inner_loop:
        law.append(("set", "command", "outer_value + shift"))
        last, tracked = "outer", "limited - shift"
    elif design.cascade:
        inner_signal = "outer_value + shift - theta_rad" if design.has_feedforward else "outer_value - theta_rad"
        law += [("set", "inner_signal", inner_signal), *_block("inner", "inner_signal", "command")]
        last, tracked = "inner", "limited"
    else:
        law += [("set", "inner_signal", "outer_value"), *_block("inner", "inner_signal", "command")]
        if design.has_feedforward:
            law.append(("set", "command", "command + shift"))
        last, tracked = "inner", "limited - shift" if design.has_feedforward else "limited"
    law += _limits(design)
    if design.limited:
        law.append(("if", "cut != 0", [("set", f"{{x:{last}_previous_out}}", tracked)]))
        law += [("set", "{x:command_m}", "limited"), ("set", "{x:cut}", "cut")]
    return law


def _spell(text: str, language: str) -> str:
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


def _in_c(statements: list[tuple], indent: str = "    ") -> list[str]:
    lines = []
    for kind, target, value in statements:
        if kind == "set":
            lines.append(f"{indent}{_spell(target, 'c')} = {_spell(value, 'c')};")
        else:
            lines += [f"{indent}if ({_spell(target, 'c')}) {{", *_in_c(value, indent + "    "), f"{indent}}}"]
    return lines


def _in_st(statements: list[tuple], indent: str = "") -> list[str]:
    lines = []
    for kind, target, value in statements:
        if kind == "set":
            lines.append(f"{indent}{_spell(target, 'st')} := {_spell(value, 'st')};")
        else:
            lines += [f"{indent}IF {_spell(target, 'st')} THEN", *_in_st(value, indent + "    "), f"{indent}END_IF;"]
    return lines


def _states(design: ControllerDesign) -> list[tuple[str, str, str]]:
    """The controller's states besides the delay line: name, C type, meaning."""
    states = []
    for name, _ in design.blocks():
        states.append((f"{name}_previous_out", "tuner_real_t", f"the {name} block's previous output"))
        states.append((f"{name}_previous_in", "tuner_real_t", f"the {name} block's previous input"))
    if design.limited:
        states.append(("command_m", "tuner_real_t", "the previous limited command, m"))
        states.append(("cut", "int", "+1 / -1: the previous command was cut from above / below; 0: not cut"))
    return states


def _locals(design: ControllerDesign) -> list[str]:
    names = ["error", "outer_value", "command", "limited"]
    names += ["shift"] if design.has_feedforward else []
    names += ["inner_signal"] if design.has_inner_loop else []
    names += ["upper", "lower"] if design.limited else []
    names += ["rate_step"] if design.stroke_rate_limit_m_s is not None else []
    return names


def _step_arguments(design: ControllerDesign) -> str:
    theta = ", tuner_real_t theta_rad" if design.cascade else ""
    return f"tuner_state_t *state, tuner_real_t y_m, tuner_real_t beta_rad, tuner_real_t speed_kmh{theta}"


def _limit_words(design: ControllerDesign) -> str:
    stroke = "TUNER_STROKE_LIMIT_M" if design.stroke_limit_m is not None else "no stroke limit"
    rate = "TUNER_STROKE_RATE_LIMIT_M_S" if design.stroke_rate_limit_m_s is not None else "no rate limit"
    return f"{stroke}, {rate}"


def controller_c(design: ControllerDesign) -> list[str]:
    """The C99 lines of ``tuner_state_t``, ``tuner_init`` and ``tuner_step`` (after ``tuner_gains_at``)."""
    delay = design.delay_samples
    states = _states(design)
    lines = [
        "/* ---- the controller the tool designed and verified (docs/model.md, the exported controller) ---- */",
        "",
        "/* One first-order block (b1 s + b0) / (a1 s + a0), discretised to (c1 z + c0) / (z + pole)",
        " * and run as out = -pole out_prev + c1 in + c0 in_prev (bumpless under scheduling). */",
        "typedef struct {",
        "    tuner_real_t pole;",
        "    tuner_real_t current_gain; /* c1 */",
        "    tuner_real_t previous_gain; /* c0 */",
        "} tuner_block_t;",
        "",
        "static inline tuner_block_t tuner_block(tuner_real_t b1, tuner_real_t b0, tuner_real_t a1, tuner_real_t a0)",
        "{",
        "    tuner_block_t block;",
        *(["    tuner_real_t k;"] if design.discretization is Discretization.TUSTIN else []),
        "    tuner_real_t n1, n0, m1, m0;",
        *_in_c(_coefficients(design)),
        "    block.pole = m0 / m1;",
        "    block.current_gain = n1 / m1;",
        "    block.previous_gain = n0 / m1;",
        "    return block;",
        "}",
        "",
        "typedef struct {",
        *(f"    {kind} {name}; /* {meaning} */" for name, kind, meaning in states),
        "    tuner_real_t delayed_m[TUNER_DELAY_SAMPLES + 1]; /* commands not yet applied, oldest first, m */",
        "} tuner_state_t;",
        "",
        "/* Every state zero: the controller at rest, as the design model starts. */",
        "static inline void tuner_init(tuner_state_t *state)",
        "{",
        "    int i;",
        *(f"    state->{name} = {'0' if kind == 'int' else 'TUNER_R(0.0)'};" for name, kind, _ in states),
        "    for (i = 0; i <= TUNER_DELAY_SAMPLES; ++i) {",
        "        state->delayed_m[i] = TUNER_R(0.0);",
        "    }",
        "}",
        "",
        "/* Call once every TUNER_SAMPLE_TIME_S with the samples of this instant and the measured",
        " * speed (km/h; the gains follow it, bumpless); write the returned stroke (m) to the",
        " * actuator at once. The computational delay of TUNER_DELAY_SAMPLES periods is inside:",
        " * the value returned was computed from the samples of TUNER_DELAY_SAMPLES calls ago",
        f" * (0 until then). Limits: {_limit_words(design)}.",
        *([" * theta_rad: the sampled wheelset angle, on which the inner loop closes."] if design.cascade else []),
        " */",
        f"static inline tuner_real_t tuner_step({_step_arguments(design)})",
        "{",
        "    const tuner_gains_t g = tuner_gains_at(speed_kmh);",
        *(
            f"    const tuner_block_t {name} = tuner_block({', '.join(_spell(a, 'c') for a in args)});"
            for name, args in design.blocks()
        ),
        *(f"    tuner_real_t {name};" for name in _locals(design)),
        "    tuner_real_t applied;",
        *(["    int cut;"] if design.limited else []),
        *(["    int i;"] if delay > 0 else []),
        *(
            []
            if design.has_feedforward
            else ["    (void)beta_rad; /* PII has no feed-forward: taken for one signature */"]
        ),
        *_in_c(_law(design)),
    ]
    if delay > 0:
        lines += [
            "    applied = state->delayed_m[0];",
            "    for (i = 0; i + 1 < TUNER_DELAY_SAMPLES; ++i) {",
            "        state->delayed_m[i] = state->delayed_m[i + 1];",
            "    }",
            "    state->delayed_m[TUNER_DELAY_SAMPLES - 1] = limited;",
        ]
    else:
        lines += ["    applied = limited;"]
    lines += ["    return applied;", "}"]
    return lines


def controller_structured_text(design: ControllerDesign, constants: list[str]) -> list[str]:
    """``FB_TunerController``: the lines of the same controller as an IEC 61131-3 function block.

    It calls an instance of ``FB_TunerSchedule`` for the gains. ``reset := TRUE`` zeroes
    the state (as ``tuner_init``); the block is at rest when first called. ``constants``
    are the declarations of its ``VAR CONSTANT`` section (the header's named constants).
    """
    delay = design.delay_samples
    names = [name for name, _ in design.blocks()]
    states = _states(design)
    lines = [
        "FUNCTION_BLOCK FB_TunerController",
        "VAR_INPUT",
        "    reset : BOOL; (* TRUE: zero every state first, as tuner_init *)",
        "    y_m : LREAL; (* lateral sensor reading, m, positive to the left *)",
        "    beta_rad : LREAL; (* ideal rear-axle angle, rad *)",
        "    speed_kmh : LREAL; (* measured vehicle speed, km/h: picks the gains, bumpless *)",
        *(
            ["    theta_rad : LREAL; (* sampled wheelset angle, rad: the inner loop closes on it *)"]
            if design.cascade
            else []
        ),
        "END_VAR",
        "VAR_OUTPUT",
        "    u_m : LREAL; (* stroke to apply now, m: computed TUNER_DELAY_SAMPLES calls ago *)",
        "END_VAR",
        "VAR CONSTANT",
        *constants,
        "END_VAR",
        "VAR",
        "    schedule : FB_TunerSchedule;",
        *(f"    {name} : {'INT' if kind == 'int' else 'LREAL'}; (* {meaning} *)" for name, kind, meaning in states),
        f"    delayed_m : ARRAY[0..{delay}] OF LREAL; (* commands not yet applied, oldest first *)",
        *(f"    {name} : LREAL;" for name in ("b1", "b0", "a1", "a0", "n1", "n0", "m1", "m0")),
        *(["    k : LREAL;"] if design.discretization is Discretization.TUSTIN else []),
        *(
            f"    {name}_{coefficient} : LREAL;"
            for name in names
            for coefficient in ("pole", "current_gain", "previous_gain")
        ),
        *(f"    {name} : LREAL;" for name in _locals(design)),
        "    cut : INT;",
        "    i : INT;",
        "END_VAR",
        "",
        "IF reset THEN",
        *(f"    {name} := {'0' if kind == 'int' else '0.0'};" for name, kind, _ in states),
        f"    FOR i := 0 TO {delay} DO",
        "        delayed_m[i] := 0.0;",
        "    END_FOR;",
        "END_IF;",
        "schedule(speed_kmh := speed_kmh);",
    ]
    for name, args in design.blocks():
        values = [_spell(arg, "st") for arg in args]
        lines += [f"b1 := {values[0]};", f"b0 := {values[1]};", f"a1 := {values[2]};", f"a0 := {values[3]};"]
        lines += _in_st(_coefficients(design))
        lines += [
            f"{name}_pole := m0 / m1;",
            f"{name}_current_gain := n1 / m1;",
            f"{name}_previous_gain := n0 / m1;",
        ]
    lines += _in_st(_law(design))
    if delay > 0:
        lines += ["u_m := delayed_m[0];"]
        if delay > 1:
            lines += [f"FOR i := 0 TO {delay - 2} DO", "    delayed_m[i] := delayed_m[i + 1];", "END_FOR;"]
        lines += [f"delayed_m[{delay - 1}] := limited;"]
    else:
        lines += ["u_m := limited;"]
    lines += ["END_FUNCTION_BLOCK"]
    return lines
