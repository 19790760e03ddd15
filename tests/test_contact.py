"""Ground contact (docs/model.md §9, Table 3.2 CoMan) against hand computations."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk.model import contact
from jaxwalk.model.contact import ContactParams

COMAN = ContactParams(k_z=81500.0, d_z=30.0, k_xy=8200.0, d_xy=30.0, mu=0.8, stiction_speed=0.01)


def _step(state, x, z, xd, zd, h=0.0):
  a = lambda v: jnp.asarray([v], jnp.float32)
  return contact.step(state, a(x), a(z), a(xd), a(zd), a(h), COMAN)


def test_one_millimetre_at_rest_gives_81_5_newton():
  _, f = _step(contact.init(1), 0.0, -0.001, 0.0, 0.0)
  assert float(f.fz[0]) == pytest.approx(81.5, rel=1e-5)


def test_normal_damping_and_its_cutoff():
  # Pressing down at 1 cm/s adds k dz d_z |zdot| = 81.5 * 30 * 0.01 = 24.45 N.
  _, f = _step(contact.init(1), 0.0, -0.001, 0.0, -0.01)
  assert float(f.fz[0]) == pytest.approx(81.5 * 1.3, rel=1e-5)
  assert float(f.cz[0]) == pytest.approx(81500 * 30 * 0.001, rel=1e-5)
  # Rising at 1/d_z or faster: no pull into the ground.
  _, f = _step(contact.init(1), 0.0, -0.001, 0.0, 1 / 30)
  assert float(f.fz[0]) == pytest.approx(0.0, abs=1e-3)
  _, f = _step(contact.init(1), 0.0, -0.001, 0.0, 0.1)
  assert float(f.fz[0]) == 0.0 and float(f.cz[0]) == 0.0
  # Above the ground: nothing.
  _, f = _step(contact.init(1), 0.0, 0.001, 0.0, -0.5)
  assert float(f.fz[0]) == 0.0


def test_stiction_starts_below_one_centimetre_per_second():
  s, f = _step(contact.init(1), 0.2, -0.001, 0.005, 0.0)
  assert bool(s.stuck[0]) and float(s.anchor[0]) == pytest.approx(0.2)
  s, f = _step(contact.init(1), 0.2, -0.001, 0.02, 0.0)
  assert not bool(s.stuck[0])
  # Sliding: -sgn(xdot) mu F_z.
  assert float(f.fx[0]) == pytest.approx(-0.8 * 81.5, rel=1e-5)


def test_stiction_spring_damper_by_hand():
  s = contact.ContactState(stuck=jnp.asarray([True]), anchor=jnp.asarray([0.0], jnp.float32))
  # 2 mm deep (F_z = 163 N), 1 mm past the anchor, moving on at 5 mm/s:
  # F_x = -8200 * 0.001 * (1 + 30 * 0.005) = -9.43 N.
  s2, f = _step(s, 0.001, -0.002, 0.005, 0.0)
  assert bool(s2.stuck[0])
  assert float(f.fx[0]) == pytest.approx(-8200 * 0.001 * 1.15, rel=1e-5)
  assert float(f.cx[0]) == pytest.approx(8200 * 0.001 * 30, rel=1e-5)


def test_slips_when_stiction_exceeds_friction_cone():
  s = contact.ContactState(stuck=jnp.asarray([True]), anchor=jnp.asarray([0.0], jnp.float32))
  # 1 mm deep: mu F_z = 65.2 N.  dx = 7.9 mm gives 64.8 N (sticks), 8.0 mm 65.6 N (slips).
  s2, f = _step(s, 0.0079, -0.001, 0.0, 0.0)
  assert bool(s2.stuck[0]) and float(f.fx[0]) == pytest.approx(-8200 * 0.0079, rel=1e-5)
  s2, f = _step(s, 0.0080, -0.001, 0.0, 0.0)
  assert not bool(s2.stuck[0])
  # A slipping point carries sliding friction, -sgn(xdot) mu F_z (zero here: xdot = 0).
  assert float(f.fx[0]) == 0.0
  s2, f = _step(s, 0.0080, -0.001, 0.004, 0.0)
  assert not bool(s2.stuck[0]) and float(f.fx[0]) == pytest.approx(-0.8 * 81.5, rel=1e-5)


def test_lifting_off_releases_stiction():
  s = contact.ContactState(stuck=jnp.asarray([True]), anchor=jnp.asarray([0.0], jnp.float32))
  s2, f = _step(s, 0.0, 0.001, 0.0, 0.0)
  assert not bool(s2.stuck[0]) and float(f.fx[0]) == 0.0


def test_ground_profile_bumps():
  # A bump of 1 cm, 10 cm half-width, every 2 m from x = 1: its top, its half height at
  # 5 cm on either side, nothing between bumps, and the next one 2 m on.
  g = contact.bumps(height=0.01, half_width=0.1, period=2.0, phase=1.0)
  h = contact.ground_height(jnp.asarray([0.0, 0.95, 1.0, 1.05, 1.2, 3.0, 2.95]), g)
  np.testing.assert_allclose(np.asarray(h), [0.0, 0.005, 0.01, 0.005, 0.0, 0.01, 0.005], atol=1e-7)
  # A 2% slope adds 0.02 x.
  s = contact.bumps(height=0.0, half_width=0.1, period=2.0, slope=0.02)
  np.testing.assert_allclose(np.asarray(contact.ground_height(jnp.asarray([0.0, 1.5]), s)), [0.0, 0.03],
                             atol=1e-7)
  assert float(contact.ground_height(jnp.asarray(3.3), contact.flat_ground())) == 0.0
  # The same point 1 mm below a bump's top is 1 mm deep.
  _, f = _step(contact.init(1), 1.0, 0.009, 0.0, 0.0, h=float(h[2]))
  assert float(f.fz[0]) == pytest.approx(81.5, rel=1e-3)
