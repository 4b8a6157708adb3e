"""Fixtures only (helpers the tests import live in tests/helpers.py)."""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "disable")

import pytest
from helpers import make_diffdrive, make_omni

from formation_mj.params import RobotParams


@pytest.fixture
def diffdrive_params() -> RobotParams:
    return make_diffdrive()


@pytest.fixture
def omni_params() -> RobotParams:
    return make_omni()
