"""Shared fixtures.

Hardware tests run only when a device is named: ``pytest --device nidaq:Dev1``.
"""

from __future__ import annotations

import pytest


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
