"""Shared fixtures.  Every rollout test uses DURATION so its compiled function is reused.

SLOW (JAXWALK_SLOW_TESTS=1, `make test-all`): the checks that repeat one code path per robot
(a compile of its own each, 10-40 s on 2 cores) run on every robot; `make test` (CI) runs each
on the robots named in `per_robot`'s `default`, which cover the code paths (DC motor and SEA,
the four sizes' scaling) in the 15 minutes CI allows."""

import os

import pytest

DURATION = 3.0
SLOW = os.environ.get("JAXWALK_SLOW_TESTS") == "1"


def per_robot(robots, default):
  """pytest params over `robots`; those not in `default` skip unless SLOW."""
  return [pytest.param(r, marks=[] if (SLOW or r in default) else pytest.mark.skip(
      reason="one more compile of the same check: JAXWALK_SLOW_TESTS=1 (make test-all) runs it"))
      for r in robots]


@pytest.fixture(scope="session")
def coman():
  from jaxwalk.sim.robot import load_robot
  return load_robot("coman")
