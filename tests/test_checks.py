"""The shared type tests behind every config check: bools and non-finite floats are not numbers."""

import math

import numpy as np
import pytest

from lerobot_djfm.checks import is_int, is_real


@pytest.mark.parametrize("value", [0, 3, -2, 0.5, -1e300, 1e-300, np.float64(0.25)])
def test_finite_ints_and_floats_are_real(value):
    assert is_real(value)


@pytest.mark.parametrize("value", [True, False, math.nan, math.inf, -math.inf, "0.5", None, [0.5], 1j])
def test_bools_non_finite_floats_and_other_types_are_not_real(value):
    assert not is_real(value)


@pytest.mark.parametrize("value, expected", [(0, True), (-7, True), (2**70, True), (True, False), (False, False),
                                             (1.0, False), ("1", False), (None, False)])
def test_is_int_refuses_bools_and_floats(value, expected):
    assert is_int(value) is expected
