"""Shared fixtures.  Every rollout test uses DURATION so its compiled function is reused."""

import pytest

DURATION = 3.0


@pytest.fixture(scope="session")
def coman():
  from jaxwalk.sim.robot import load_robot
  return load_robot("coman")
