"""Every docstring example in the package runs and shows what it says (doctest)."""

from __future__ import annotations

import doctest
import importlib

import pytest
from support import REPO

PACKAGE = REPO / 'bearing_monitor'
#: Modules that import rclpy or message types at import time: their examples are
#: plain Python too, but importing them belongs to the ROS tiers.
ROS_LAYERS = ('nodes', 'msgs', 'commands')


def _with_examples() -> list[str]:
    out = []
    for path in sorted(PACKAGE.rglob('*.py')):
        rel = path.relative_to(REPO).with_suffix('')
        if '>>> ' in path.read_text() and rel.parts[1] not in ROS_LAYERS:
            out.append('.'.join(rel.parts).removesuffix('.__init__'))
    return out


MODULES = _with_examples()


def test_the_package_has_examples() -> None:
    assert len(MODULES) >= 5, MODULES


@pytest.mark.parametrize('name', MODULES)
def test_docstring_examples(name: str) -> None:
    result = doctest.testmod(importlib.import_module(name), optionflags=doctest.ELLIPSIS,
                             report=True, verbose=False)
    assert result.attempted > 0 and result.failed == 0, result


def test_the_cli_options_examples() -> None:
    """commands/options.py has no rclpy: its examples run here too."""
    result = doctest.testmod(importlib.import_module('bearing_monitor.commands.options'))
    assert result.attempted > 0 and result.failed == 0, result
