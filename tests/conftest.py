"""Fixtures shared by the test modules."""

from __future__ import annotations

import pytest

import rollmatch as rm


@pytest.fixture(scope="module")
def veh():
    """The default vehicle, ``paper-sedan`` (frozen: one per module is safe to share)."""
    return rm.load_vehicle("paper-sedan")
