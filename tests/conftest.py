"""Test-suite settings: tests that start servers run one after another on one xdist worker.

``bash scripts/test`` runs the suite on two workers (``-n 2 --dist loadgroup``); the ROS
integration tests (each starts a roscore and nodes) and the Ray tests (which join one
Ray cluster) keep to their own group, so that at most one of each runs at a time.
"""

from __future__ import annotations

import pytest

_GROUPS = {"test_ros_integration.py": "ros", "test_ray_backend.py": "ray"}


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        group = _GROUPS.get(item.path.name)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
