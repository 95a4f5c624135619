"""The dimension of the FOP's feasible set on sets whose dimension is known."""

import numpy as np
import pytest

from methods.structured import FOPData
from methods.structured.geometry import feasible_dimension


def test_a_box_with_pinned_variables_keeps_the_free_ones():
    lb = np.zeros(5)
    ub = np.array([1.0, 0.0, 2.0, 0.0, 3.0])  # two variables pinned at 0
    free = feasible_dimension(FOPData(c=np.zeros(5), lb=lb, ub=ub), None)
    assert (free.m, free.dimension, free.fixed) == (5, 3, 2)


def test_a_simplex_loses_one_dimension_to_its_equality():
    data = FOPData(c=np.zeros(4), B=np.ones((1, 4)), a=np.zeros(1), relation="eq", lb=0.0)
    assert feasible_dimension(data, np.array([1.0])).dimension == 3


def test_inequalities_that_sum_to_an_identity_are_implicit_equalities():
    """x1 + x2 >= 1 and x1 + x2 <= 1 written as two ge rows (a + Bu >= xhat): tight on the
    whole set, so the line x1 + x2 = 1 in the box: dimension 1 of 2, and 2 at a looser
    subgoal."""
    B = np.array([[1.0, 1.0], [-1.0, -1.0]])
    data = FOPData(c=np.zeros(2), B=B, a=np.zeros(2), relation="ge", lb=0.0, ub=1.0)
    tight = feasible_dimension(data, np.array([1.0, -1.0]))
    assert tight.dimension == 1 and tight.implicit == 2
    assert feasible_dimension(data, np.array([0.5, -1.5])).dimension == 2


def test_an_empty_set_is_refused_with_the_reason():
    data = FOPData(c=np.zeros(2), B=np.ones((1, 2)), a=np.zeros(1), relation="ge", lb=0.0,
                   ub=1.0)
    with pytest.raises(ValueError, match="no feasible point"):
        feasible_dimension(data, np.array([3.0]))
