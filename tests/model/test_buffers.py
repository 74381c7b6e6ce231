"""tuner.model.buffers: the same numbers as CasADi's own call, without its matrix types."""

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tuner.model.buffers import evaluated
from tuner.model.evaluate import design_plant
from tuner.model.loop import loop_model
from tuner.model.samples import frequency_derivatives, linearised
from tuner.spec.schema import load_spec

SPEC = Path(__file__).resolve().parents[2] / "specs" / "t2000.yaml"


def _called(function, *inputs):
    return [np.array(ca.densify(value)) for value in function(*inputs)]


def test_a_mapped_loop_function_gives_the_bits_of_casadis_call():
    spec = load_spec(SPEC)
    model = loop_model(spec.controller)
    rng = np.random.default_rng(3)
    count = 7
    gains = rng.uniform(0.1, 3.0, (len(model.gain_keys), count))
    plants = np.column_stack([design_plant(spec, speed) for speed in np.linspace(4.0, 20.0, count)])
    mapped = linearised(model).map(count)  # sparse outputs: the matrices and their derivatives
    for ours, theirs in zip(evaluated(mapped, gains, plants), _called(mapped, gains, plants), strict=True):
        assert ours.shape == theirs.shape
        assert np.array_equal(ours, theirs)


def test_an_input_given_once_is_repeated_for_every_call_of_a_map():
    spec = load_spec(SPEC)
    model = loop_model(spec.controller)
    mapped = frequency_derivatives(model).map(5)
    gains = np.linspace(0.5, 2.0, len(model.gain_keys))
    plant = design_plant(spec, 12.0)
    omegas = np.logspace(-1, 2, 5)[None, :]
    ours = evaluated(mapped, gains, plant, omegas)
    for mine, theirs in zip(ours, _called(mapped, gains, plant, omegas), strict=True):
        assert np.array_equal(mine, theirs)


def test_a_wrong_shape_is_refused_and_the_results_are_new_arrays():
    x = ca.SX.sym("x", 2, 3)
    function = ca.Function("twice", [x], [2 * x])
    value = np.arange(6.0).reshape(2, 3)
    first = evaluated(function, value)[0]
    assert np.array_equal(first, 2 * value)
    evaluated(function, value + 1)
    assert np.array_equal(first, 2 * value)  # not overwritten by the next evaluation
    with pytest.raises(ValueError, match="twice: input 0 is 2 x 2, expected 2 x 3"):
        evaluated(function, value[:, :2])
    with pytest.raises(TypeError, match="expected 1 inputs"):
        evaluated(function, value, value)
