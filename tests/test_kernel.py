"""The one-kernel engine (jaxwalk/sim/kernel.py) against the reference XLA engine.

The kernel runs walker.step through a per-element interpreter of its jaxpr.  Here, on all
four robots (in `make test-all`, JAXWALK_SLOW_TESTS=1: the engine is GPU-only and
CI has none; `make test` keeps the pack/unpack and engine-name checks):
- the interpreter on NumPy lanes (the same code path the kernel traces, no compile) steps
  two walks of different parameters and pushes like the reference engine: accelerations
  of the first step to float32 rounding, joint angles after N_STEPS to 1e-3 rad, and
  every integer and bool field (gait phases, stiction, alive) exactly;
- the Pallas kernel lowers to Triton IR (the GPU lowering, run on the CPU), so every
  operation of the step has a Triton rule.
The Pallas kernel itself in interpret mode compiles for ~6-9 min on this 2-core CPU (XLA
CPU on ~15k scalar-vector operations), so that check runs only with JAXWALK_SLOW_TESTS=1.
"""


import jax
import jax.numpy as jnp
import numpy as np
import pytest

from conftest import SLOW, per_robot
from jaxwalk.assembly.params import as_reflex_params
from jaxwalk.model.contact import Ground, bumps
from jaxwalk.sim import kernel, rollout, walker
from jaxwalk.sim.robot import load_robot, with_engine

ROBOTS = ("coman", "nao", "walkman", "atlas")
N_STEPS = 24          # interpreted steps per robot (~0.5 s each on NumPy lanes)
HORIZON = 120000      # n_steps the step is built for (only "alive past the end" reads it)


def _setup(robot):
  x = np.tile(np.asarray(robot.space.gh10, np.float32)[None], (2, 1))
  x[1] = np.clip(x[1] * 1.02, robot.space.lower, robot.space.upper)
  rp = as_reflex_params(jnp.asarray(x))
  states = rollout._initial_states(robot, rp, jnp.asarray([0.0, 0.15], jnp.float32))
  # A row of bumps under the second walk only: one ground per walk, as a search uses.
  ground = bumps([0.0, 0.01], [0.05, 0.05], [0.5, 0.5], [0.0, 0.02])
  ground = Ground(*(jnp.broadcast_to(v, (2,)) for v in ground))
  return rp, states, ground


def _reference(robot, rp, states, ground, n):
  def one(s, p, g):
    body = lambda s, k: (walker.step(robot, p, s, g, k, HORIZON)[0], s.qvel)
    return jax.lax.scan(body, s, jnp.arange(n, dtype=jnp.int32))
  return jax.jit(jax.vmap(one))(states, rp, ground)


def _kernel_numpy(robot, rp, states, ground, n):
  lay = kernel.layout(robot)
  sf, si, d = kernel.pack(lay, states)
  g_rows = jnp.stack([jnp.asarray(v, jnp.float32) for v in ground])
  first = kernel.numpy_chunk(robot, HORIZON, sf, si, d, kernel._param_rows(rp, 2), g_rows, 0, 1)
  last = kernel.numpy_chunk(robot, HORIZON, *first, kernel._param_rows(rp, 2), g_rows, 1, n - 1)
  return (kernel.unpack(lay, *(jnp.asarray(a) for a in first)),
          kernel.unpack(lay, *(jnp.asarray(a) for a in last)))


@pytest.mark.parametrize("name", per_robot(ROBOTS, ()))
def test_interpreted_step_matches_reference(name):
  robot = load_robot(name)
  rp, states, ground = _setup(robot)
  ref, ref_qvel = _reference(robot, rp, states, ground, N_STEPS)
  one, last = _kernel_numpy(robot, rp, states, ground, N_STEPS)
  # Accelerations of the first step: (v1 - v0) / dt of both, to float32 rounding of the
  # largest (a few 1e-7 relative per operation over a chain of a few hundred).
  dt = robot.dt
  acc_ref = (np.asarray(ref_qvel[:, 1]) - np.asarray(states.qvel)) / dt
  acc = (np.asarray(one.qvel) - np.asarray(states.qvel)) / dt
  scale = max(1.0, float(np.max(np.abs(acc_ref))))
  assert np.max(np.abs(acc - acc_ref)) <= 1e-3 * scale
  # Joint angles after N_STEPS, and every discrete field exactly.
  assert np.max(np.abs(np.asarray(last.qpos) - np.asarray(ref.qpos))) <= 1e-3
  for a, b in zip(jax.tree_util.tree_leaves(last), jax.tree_util.tree_leaves(ref)):
    if a.dtype != jnp.float32:
      np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
  np.testing.assert_array_equal(np.asarray(last.steps_alive), [N_STEPS, N_STEPS])


@pytest.mark.parametrize("name", per_robot(ROBOTS, ()))
def test_kernel_lowers_to_triton(name):
  robot = load_robot(name)
  lay = kernel.layout(robot)
  b = 64
  length, width = lay.delay_shape
  args = (jax.ShapeDtypeStruct((1,), jnp.int32),
          jax.ShapeDtypeStruct((kernel._n_params(robot), b), jnp.float32),
          jax.ShapeDtypeStruct((5, b), jnp.float32),
          jax.ShapeDtypeStruct((lay.n_f, b), jnp.float32),
          jax.ShapeDtypeStruct((lay.n_i, b), jnp.int32),
          jax.ShapeDtypeStruct((length, width, b), jnp.float32))
  cfg = kernel.KernelConfig(block=32, k_steps=kernel.K_STEPS, interpret=False)
  call = kernel.chunk_fn(robot, HORIZON, b, cfg)
  text = jax.jit(call).trace(*args).lower(lowering_platforms=("cuda",)).as_text()
  assert "triton" in text


def test_pack_unpack_roundtrip(coman):
  rp, states, _ = _setup(coman)
  lay = kernel.layout(coman)
  back = kernel.unpack(lay, *kernel.pack(lay, states))
  for a, b in zip(jax.tree_util.tree_leaves(back), jax.tree_util.tree_leaves(states)):
    assert a.dtype == b.dtype and a.shape == b.shape
    np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_engine_names_reach_rollout(coman, monkeypatch):
  pallas = with_engine(coman, "pallas")
  assert rollout._simulate_fn(pallas, 100) is kernel.simulate_fn(pallas, 100, kernel.kernel_config())
  assert pallas.physics is coman.physics and pallas.cfg.engine == "pallas"
  with pytest.raises(ValueError):
    with_engine(coman, "mjx")   # the kernel steps the planar physics only
  from jaxwalk.assembly.config import load_robot_config
  monkeypatch.setenv("JAXWALK_ENGINE", "unroll")
  assert load_robot_config(coman.cfg.folder).engine == "unroll"
  monkeypatch.setenv("JAXWALK_KERNEL", "block=64,k=100")
  assert kernel.kernel_config() == kernel.KernelConfig(block=64, k_steps=100)


@pytest.mark.skipif(not SLOW,
                    reason="Pallas interpret mode compiles for ~6-9 min on a 2-core CPU")
def test_pallas_interpret_matches_reference(coman):
  rp, states, ground = _setup(coman)
  n = 40
  cfg = kernel.KernelConfig(block=4, k_steps=n // 2, interpret=True)
  ref, _ = _reference(coman, rp, states, ground, n)
  lay = kernel.layout(coman)
  sf, si, d = (kernel._pad(a, 4) for a in kernel.pack(lay, states))
  g_rows = kernel._pad(jnp.stack([jnp.asarray(v, jnp.float32) for v in ground]), 4)
  p_rows = kernel._pad(kernel._param_rows(rp, 2), 4)
  call = jax.jit(kernel.chunk_fn(coman, HORIZON, 4, cfg))
  for c in range(2):   # two launches: the state and the delay line carry over
    sf, si, d = call(jnp.full((1,), c * (n // 2), jnp.int32), p_rows, g_rows, sf, si, d)
  got = kernel.unpack(lay, sf[:, :2], si[:, :2], d[..., :2])
  assert np.max(np.abs(np.asarray(got.qpos) - np.asarray(ref.qpos))) <= 1e-3
  np.testing.assert_array_equal(np.asarray(got.steps_alive), [n, n])
