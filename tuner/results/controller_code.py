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

The law is written once (:func:`tuner.results.controller_law.law`) in a small neutral
notation that :mod:`tuner.results.controller_law` spells in each language.
"""

from tuner.results.controller_law import (
    FLOAT_ERROR_RELATIVE,
    SIGNALS,
    ControllerDesign,
    coefficients,
    controller_states,
    in_c,
    in_st,
    law,
    local_names,
    spell,
)
from tuner.spec.schema import Discretization

__all__ = ["ControllerDesign", "controller_c", "controller_structured_text", "SIGNALS", "FLOAT_ERROR_RELATIVE"]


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
    states = controller_states(design)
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
        *in_c(coefficients(design)),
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
            f"    const tuner_block_t {name} = tuner_block({', '.join(spell(a, 'c') for a in args)});"
            for name, args in design.blocks()
        ),
        *(f"    tuner_real_t {name};" for name in local_names(design)),
        "    tuner_real_t applied;",
        *(["    int cut;"] if design.limited else []),
        *(["    int i;"] if delay > 0 else []),
        *(
            []
            if design.has_feedforward
            else ["    (void)beta_rad; /* PII has no feed-forward: taken for one signature */"]
        ),
        *in_c(law(design)),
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
    states = controller_states(design)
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
        *(f"    {name} : LREAL;" for name in local_names(design)),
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
        values = [spell(arg, "st") for arg in args]
        lines += [f"b1 := {values[0]};", f"b0 := {values[1]};", f"a1 := {values[2]};", f"a0 := {values[3]};"]
        lines += in_st(coefficients(design))
        lines += [
            f"{name}_pole := m0 / m1;",
            f"{name}_current_gain := n1 / m1;",
            f"{name}_previous_gain := n0 / m1;",
        ]
    lines += in_st(law(design))
    if delay > 0:
        lines += ["u_m := delayed_m[0];"]
        if delay > 1:
            lines += [f"FOR i := 0 TO {delay - 2} DO", "    delayed_m[i] := delayed_m[i + 1];", "END_FOR;"]
        lines += [f"delayed_m[{delay - 1}] := limited;"]
    else:
        lines += ["u_m := limited;"]
    lines += ["END_FUNCTION_BLOCK"]
    return lines
