"""Hill muscle (docs/model.md §3) against values computed by hand."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxwalk.model import muscle
from jaxwalk.model.muscle import HillConstants, MuscleParams

K = HillConstants()


def _params(**kw):
  base = dict(F_max=1000.0, v_max=-12 * 0.05, l_opt=0.05, l_slack=0.3, mass=0.5, lam=0.5)
  base.update(kw)
  return MuscleParams(*[jnp.asarray([v], jnp.float32) for v in base.values()])


def test_force_length_is_one_at_optimum_and_005_at_width():
  l_opt = 0.08
  assert float(muscle.force_length(jnp.float32(l_opt), l_opt)) == pytest.approx(1.0)
  for l in (l_opt * (1 + 0.56), l_opt * (1 - 0.56)):
    assert float(muscle.force_length(jnp.float32(l), l_opt)) == pytest.approx(0.05, rel=1e-5)


def test_force_velocity_endpoints():
  v_max = -0.6
  assert float(muscle.force_velocity(jnp.float32(0.0), v_max)) == pytest.approx(1.0)
  assert float(muscle.force_velocity(jnp.float32(v_max), v_max)) == pytest.approx(0.0, abs=1e-6)
  # Halfway to v_max: (v_max - v/2)/(v_max + K v/2) = (0.5 v_max)/(3.5 v_max) = 1/7.
  assert float(muscle.force_velocity(jnp.float32(v_max / 2), v_max)) == pytest.approx(1 / 7, rel=1e-5)
  # Lengthening at |v_max|: N + (N-1)(v_max + |v_max|)/(7.56 K |v_max| - v_max) = 1.5.
  assert float(muscle.force_velocity(jnp.float32(-v_max), v_max)) == pytest.approx(1.5, rel=1e-5)


@pytest.mark.parametrize("jit", [False, True])
def test_inverse_force_velocity_round_trips(jit):
  v_max = -0.6
  v = jnp.linspace(v_max, 3 * abs(v_max), 101)
  fv = muscle.force_velocity(v, v_max)
  inv = jax.jit(muscle.inverse_force_velocity) if jit else muscle.inverse_force_velocity
  np.testing.assert_allclose(np.asarray(inv(fv, v_max)), np.asarray(v), atol=2e-5)


def test_inverse_force_velocity_is_bounded_beyond_asymptote():
  v = muscle.inverse_force_velocity(jnp.asarray([2.0, 1e9, -5.0, jnp.nan]), -0.6)
  assert np.all(np.isfinite(np.asarray(v[:3])))
  assert float(jnp.max(jnp.abs(v[:3]))) <= 10 * 0.6 + 1e-6


def test_series_elastic_reaches_fmax_at_eps_ref():
  l_slack, F_max = 0.26, 4000.0
  assert float(muscle.series_elastic(jnp.float32(l_slack * 1.04), l_slack, F_max)) == pytest.approx(F_max, rel=1e-5)
  assert float(muscle.series_elastic(jnp.float32(l_slack * 1.02), l_slack, F_max)) == pytest.approx(F_max / 4, rel=1e-5)
  assert float(muscle.series_elastic(jnp.float32(l_slack * 0.9), l_slack, F_max)) == 0.0


def test_parallel_and_buffer_elastic():
  l_opt, F_max = 0.1, 1000.0
  # l_ce = l_opt (1 + w): f_pe = 1.
  assert float(muscle.parallel_elastic_factor(jnp.float32(l_opt * 1.56), l_opt)) == pytest.approx(1.0, rel=1e-5)
  assert float(muscle.parallel_elastic_factor(jnp.float32(l_opt * 0.9), l_opt)) == 0.0
  # l_ce = l_min - l_opt w / 2: F_be = F_max.
  l = l_opt * (1 - 0.56) - l_opt * 0.28
  assert float(muscle.buffer_elastic(jnp.float32(l), l_opt, F_max)) == pytest.approx(F_max, rel=1e-4)
  assert float(muscle.buffer_elastic(jnp.float32(l_opt), l_opt, F_max)) == 0.0


def test_activation_step_is_exact_first_order():
  a = muscle.activation_step(jnp.float32(0.01), 1.0, dt=0.01, tau=0.01)
  assert float(a) == pytest.approx(1.0 - 0.99 * math.exp(-1.0), rel=1e-6)
  # Stimulation is clipped to [S_MIN, 1].
  assert float(muscle.activation_step(jnp.float32(0.5), 5.0, 1.0, 1e-6)) == pytest.approx(1.0)
  assert float(muscle.activation_step(jnp.float32(0.5), -1.0, 1.0, 1e-6)) == pytest.approx(0.01)


def test_equilibrium_length_balances_tendon_and_fibre():
  p = _params()
  l_mtu = jnp.asarray([0.05 + 0.3 * 1.02], jnp.float32)
  act = jnp.asarray([0.5], jnp.float32)
  l_ce = muscle.equilibrium_length(l_mtu, act, p)
  f_se = muscle.series_elastic(l_mtu - l_ce, p.l_slack, p.F_max)
  f_ce = act * p.F_max * muscle.force_length(l_ce, p.l_opt)
  f_pe = p.F_max * muscle.parallel_elastic_factor(l_ce, p.l_opt)
  np.testing.assert_allclose(np.asarray(f_se), np.asarray(f_ce + f_pe), rtol=1e-3)
  # And the fibre is then at rest.
  v, *_ = muscle.fibre_velocity(l_ce, act, l_mtu, p)
  assert abs(float(v[0])) < 1e-3


def test_isometric_contraction_shortens_fibre():
  p = _params()
  l_mtu = jnp.asarray([0.35], jnp.float32)
  state = muscle.init(l_mtu, 0.01, p)
  out = muscle.output(state._replace(act=jnp.asarray([1.0])), l_mtu, p)
  assert float(out.v_ce[0]) < 0.0


def test_extreme_states_stay_finite():
  p = _params()
  l_ce = jnp.asarray([1e-6, 0.05, 10.0], jnp.float32)
  act = jnp.asarray([0.01, 1.0, 0.01], jnp.float32)
  l_mtu = jnp.asarray([0.0, 10.0, 0.01], jnp.float32)
  v, f, *_ = muscle.fibre_velocity(l_ce, act, l_mtu, MuscleParams(*[jnp.repeat(a, 3) for a in p]))
  assert np.all(np.isfinite(np.asarray(v))) and np.all(np.isfinite(np.asarray(f)))
