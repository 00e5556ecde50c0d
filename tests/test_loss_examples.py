"""Every public loss's class docstring example runs when pasted into an empty session."""

import doctest

import pytest

import quasinav.objectives as objectives


@pytest.mark.parametrize("name", objectives.__all__)
def test_class_example_is_self_contained(name):
    cls = getattr(objectives, name)
    tests = doctest.DocTestFinder(recurse=False).find(cls, name, globs={})  # no module globals: as if pasted
    assert tests and tests[0].examples, f"{name} has no example"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS)
    for test in tests:
        runner.run(test)
    assert runner.summarize(verbose=False).failed == 0
