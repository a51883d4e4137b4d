"""The usage examples in the modules' docstrings run and give what they show (doctest)."""

import doctest
import importlib

import pytest

MODULES = ["cfd.kinematics", "coupling.periodic", "coupling.rbf", "coupling.transfer", "coupling.beam_spline",
           "coupling.fixed_wing", "coupling.strip_flutter"]


@pytest.mark.usefixtures("one_numba_thread")
@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name):
    module = importlib.import_module(name)
    result = doctest.testmod(module, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.attempted > 0, f"{name} has no example"
    assert result.failed == 0
