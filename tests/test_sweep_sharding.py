"""The sharded generation: one generation of a tiny sweep spread over 4 (forced host) CPU
devices matches the same generation on 1 device, and a checkpoint saved on 4 devices resumes
on 1.  Runs in a subprocess, since the device count is fixed when jax starts.

What "matches" can mean: the same walk gives the same numbers to float32 rounding whatever
the device count -- checked on 60 steps, where rounding has not grown -- but XLA CPU
vectorizes a batch of 3 walks per device differently from 12 on one (a remainder loop
against vector lanes), and over the 2.5 s of a search walk the walking robot's chaos can
grow those last bits into a percent of fitness.  So the generation's fitness is compared at
a percent, and its ranking and CMA-ES update where the fitnesses are that close."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from conftest import SLOW


SCRIPT = textwrap.dedent("""
    import json, sys, tempfile
    import jax, numpy as np
    from jaxwalk.search.checkpoint import Checkpoints
    from jaxwalk.search.optimizer import Optimizer, OptimizerConfig, RunSpec
    from jaxwalk.sim.robot import load_robot

    assert jax.device_count() == 4, jax.devices()
    robot = load_robot("coman")
    # 2 instances x 5 particles = 10 walks: padded to 12 on 4 devices.
    cfg = OptimizerConfig(robot="coman", runs=(RunSpec(0.5, 0), RunSpec(0.7, 1)), popsize=5,
                          generations=1, duration=float(sys.argv[1]), sigma=0.05,
                          init_params=tuple(float(v) for v in robot.space.gh10))
    out = {}
    for n in (4, 1):
      opt = Optimizer(robot, cfg, devices=n)
      state, stats = opt.generation(opt.init())
      out[n] = {"fitness": np.asarray(stats.fitness).tolist(),
                "mean": np.asarray(state.es.mean).tolist(),
                "best": np.asarray(state.best_fitness).tolist(),
                "steps": int(stats.steps), "mesh": opt.n_devices,
                "sharding": str(state.es.mean.sharding)}
      if n == 4:
        folder = tempfile.mkdtemp()
        ckpt = Checkpoints(folder)
        ckpt.save(1, state, {"identity": cfg.identity(), "generation": 1})
        saved = state
      else:
        restored, _ = ckpt.restore(1, opt.init(), cfg.identity())
        ckpt.close()
        same = jax.tree_util.tree_map(lambda a, b: bool(np.array_equal(np.asarray(a), np.asarray(b))),
                                      restored, saved)
        out["restored_on_1"] = all(jax.tree_util.tree_leaves(same))
        out["restored_devices"] = len(restored.es.mean.sharding.device_set)
    # The same 10 walks for 60 steps, sharded over 4 devices and on 1.
    from jaxwalk.sim import rollout
    from jaxwalk.search import sharding
    import jax.numpy as jnp
    x = jnp.asarray(np.tile(robot.space.gh10, (10, 1)) * (1 + 0.01 * np.arange(10)[:, None] / 10),
                    jnp.float32)
    x = jnp.clip(x, robot.space.lower, robot.space.upper)
    push = jnp.linspace(-0.02, 0.02, 10, dtype=jnp.float32)
    fn = rollout._simulate_fn(robot, 60)
    runs = {}
    for n in (4, 1):
      f = jax.jit(sharding.shard_batch(fn, sharding.make_mesh(n)))
      s = f(x, rollout.flat_ground(), push)
      runs[n] = np.concatenate([np.asarray(s.qpos), np.asarray(s.qvel)], axis=1).tolist()
    out["short"] = runs
    # The same walks, each on its own ground (bumps under the feet at ten phases): split
    # over the devices with the walks, padded 10 -> 12; on 1 device each walk must match
    # that walk run on its ground given as one ground for the batch.
    from jaxwalk.model.contact import bumps
    full = lambda v: jnp.full((10,), v, jnp.float32)
    phase = jnp.linspace(-0.1, 0.1, 10, dtype=jnp.float32)
    per_walk = bumps(full(0.01), full(0.03), full(0.3), phase, full(0.0))
    own = {}
    for n in (4, 1):
      f = jax.jit(sharding.shard_batch(fn, sharding.make_mesh(n)))
      s = f(x, per_walk, push)
      own[n] = np.concatenate([np.asarray(s.qpos), np.asarray(s.qvel)], axis=1).tolist()
    rows = []
    for k in range(10):
      s = f(x, bumps(0.01, 0.03, 0.3, phase[k]), push)
      rows.append(np.concatenate([np.asarray(s.qpos), np.asarray(s.qvel)], axis=1)[k].tolist())
    own["each"] = rows
    out["own_ground"] = own
    print("RESULT " + json.dumps(out))
""")


@pytest.mark.skipif(not SLOW, reason="a fresh process compiling six sharded functions (~2 min "
                    "of CI's 15): JAXWALK_SLOW_TESTS=1 (make test-all) runs it")
def test_four_devices_match_one():
  env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=4",
             JAX_PLATFORMS="cpu")
  env.pop("JAXWALK_DEVICES", None)
  proc = subprocess.run([sys.executable, "-c", SCRIPT, "2.5"], env=env,
                        capture_output=True, text=True, timeout=900)
  assert proc.returncode == 0, proc.stdout + proc.stderr
  line = [l for l in proc.stdout.splitlines() if l.startswith("RESULT ")][-1]
  out = json.loads(line[len("RESULT "):])
  four, one = out["4"], out["1"]
  assert four["mesh"] == 4 and one["mesh"] == 1
  f4, f1 = np.asarray(four["fitness"]), np.asarray(one["fitness"])
  assert f4.shape == (2, 5)                      # the padding is dropped before tell
  short4, short1 = (np.asarray(out["short"][k]) for k in ("4", "1"))
  np.testing.assert_allclose(short4, short1, rtol=1e-5, atol=1e-5)
  own4, own1, each = (np.asarray(out["own_ground"][k]) for k in ("4", "1", "each"))
  np.testing.assert_allclose(own4, own1, rtol=1e-5, atol=1e-5)
  np.testing.assert_allclose(own1, each, rtol=1e-5, atol=1e-5)
  assert np.abs(own1 - short1).max() > 1e-4     # the bumps did reach the feet
  np.testing.assert_allclose(f4, f1, rtol=0.03, atol=1e-3)
  np.testing.assert_allclose(four["mean"], one["mean"], atol=0.02)
  assert four["steps"] == one["steps"] or abs(four["steps"] - one["steps"]) < 500
  assert "P()" in four["sharding"]               # the CMA-ES state stays replicated
  # A checkpoint of the 4-device run restores bit-identically onto 1 device.
  assert out["restored_on_1"] and out["restored_devices"] == 1


# -- host devices (sharding.use_cpu_cores, called first by the CLI) -----------------------
_COUNT = ("from jaxwalk.search import sharding; import jax; "
          "n = sharding.use_cpu_cores(); print(n, jax.device_count())")


def _devices_in_fresh_process(**env_overrides):
  env = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAXWALK_CPU_DEVICES")}
  env.update(env_overrides, JAX_PLATFORMS="cpu")
  proc = subprocess.run([sys.executable, "-c", _COUNT], env=env, capture_output=True, text=True,
                        timeout=120)
  return proc


def test_one_host_device_by_default():
  # One since the batch compacts (rollout.COMPACT_FACTOR): see sharding.use_cpu_cores.
  made, count = _devices_in_fresh_process().stdout.split()
  assert made == "None" and count == "1"


def test_two_host_devices_when_asked():
  made, count = _devices_in_fresh_process(JAXWALK_CPU_DEVICES="2").stdout.split()
  assert made == "2" and count == "2"


# With two host devices on two cores, every device's copy of the (replicated) CMA-ES ask
# diagonalised its batch of 20 covariances through jaxlib's ParallelBatchMap, which splits a
# big enough batch into tasks on XLA's intra-op pool and waits for them: both pool threads
# waited, none ran the tasks, and the first generation of a CoMan sweep hung (gdb: both
# tf_XLAEigen threads in lapack_ssyevd_ffi -> ParallelBatchMap -> BlockingCounter::Wait).
# This ask alone hung at 68b3a71 (rc 124 after 90 s); it takes seconds now.
_ASK = textwrap.dedent("""
    import jax
    from jaxwalk.search.optimizer import Optimizer, OptimizerConfig, RunSpec
    from jaxwalk.sim.robot import load_robot
    assert jax.device_count() == 2, jax.devices()
    robot = load_robot("coman")
    cfg = OptimizerConfig(robot="coman", runs=tuple(RunSpec(0.5, r) for r in range(20)), popsize=8,
                          generations=1, duration=3.0, sigma=0.1,
                          init_params=tuple(float(v) for v in robot.space.gh10))
    opt = Optimizer(robot, cfg, devices=2)
    ask = jax.jit(lambda s: opt._ask(s)[0], out_shardings=opt.replicated)
    s = opt.init()
    for _ in range(5):
      pop = ask(s).block_until_ready()
    print(pop.shape)
""")


def test_cma_ask_of_20_runs_on_two_host_devices_does_not_hang():
  env = {k: v for k, v in os.environ.items() if k != "JAXWALK_CPU_DEVICES"}
  env.update(XLA_FLAGS="--xla_force_host_platform_device_count=2", JAX_PLATFORMS="cpu")
  try:
    proc = subprocess.run([sys.executable, "-c", _ASK], env=env, capture_output=True, text=True,
                          timeout=150)
  except subprocess.TimeoutExpired:
    pytest.fail("the sharded CMA-ES ask of 20 runs hung on two host devices")
  assert proc.returncode == 0, proc.stderr[-2000:]
  assert proc.stdout.split()[-3:] == ["(20,", "8,", "20)"]


def test_cpu_device_count_from_the_environment():
  assert _devices_in_fresh_process(JAXWALK_CPU_DEVICES="3").stdout.split()[:2] == ["3", "3"]


def test_an_explicit_xla_flag_is_left_alone():
  out = _devices_in_fresh_process(XLA_FLAGS="--xla_force_host_platform_device_count=1",
                                  JAXWALK_CPU_DEVICES="3")
  assert out.stdout.split()[:2] == ["None", "1"]


@pytest.mark.parametrize("value", ["two", "0"])
def test_a_bad_cpu_device_count_is_one_line_error(value):
  env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
  env.update(JAXWALK_CPU_DEVICES=value, JAX_PLATFORMS="cpu")
  proc = subprocess.run([sys.executable, "-m", "jaxwalk.cli", "best", "no-such-run"], env=env,
                        capture_output=True, text=True, timeout=120)
  assert proc.returncode == 2
  assert proc.stderr.strip().splitlines() == [proc.stderr.strip()]
  assert proc.stderr.startswith("error: JAXWALK_CPU_DEVICES")
