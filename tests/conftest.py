"""Shared fixtures.

Hardware tests run only when a device is named: ``pytest --device nidaq:Dev1``.
"""

from __future__ import annotations

import signal

import pytest


def pytest_configure(config):
    """A suite started in the background of a shell (``pytest &``) inherits SIGINT and
    SIGQUIT ignored, and so would every run it starts: the tests of Ctrl-C would then test
    nothing. They are given back their default actions, as in a terminal."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGQUIT) is signal.SIG_IGN:
        signal.signal(signal.SIGQUIT, signal.SIG_DFL)


def pytest_addoption(parser):
    parser.addoption(
        "--device",
        action="append",
        default=[],
        help="backend spec of a real device to run the hardware tests on, e.g. nidaq:Dev1",
    )


def pytest_collection_modifyitems(config, items):
    if config.getoption("--device"):
        return
    skip = pytest.mark.skip(reason="hardware test: name a device with --device SPEC")
    for item in items:
        if "hardware" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def devices(request):
    return request.config.getoption("--device")
