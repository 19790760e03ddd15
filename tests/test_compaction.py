"""Compaction (rollout._simulate_fn, "lanes" layout): once few of a batch's walks are still
walking, they go on in a smaller batch, and the walks are the walks of the batch that never
shrank -- the same steps, falls and metrics -- on one device and sharded over two, where the
devices move to the smaller size together.  Runs in a subprocess (two host devices are fixed
when jax starts).

16 walks of CoMan's shipped gait, each parameter moved by a draw of 0.15 of its range: most
fall within the 4 s (2.6-3.9 s), two or three walk to the end; with compact_min 4 the batch
halves (rollout.COMPACT_FACTOR) to 8 and then 4 walks (8 -> 4 per device on two) once no more
than that many walk on (on any device), so the last walks run in the smallest batch.  On this CPU the compacted walks were the
same to the last bit (2026-12-18); float32 may round another way in a batch of another size,
which over 4 s would show as a small difference, so the floats are compared at 1e-4."""

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from jaxwalk.sim import rollout as R


def test_compaction_sizes_by_hand():
  assert R.COMPACT_FACTOR == 2 and R.COMPACT_MIN == 32
  assert R.compaction_sizes(2000) == [2000, 1000, 500, 250, 125, 62]   # 62 // 2 = 31 < 32
  assert R.compaction_sizes(2000, 32, 4) == [2000, 500, 125]           # 125 // 4 = 31 < 32
  assert R.compaction_sizes(1000, 32, 4) == [1000, 250, 62]
  assert R.compaction_sizes(128, 32, 4) == [128, 32]
  assert R.compaction_sizes(100, 32, 4) == [100]
  assert R.compaction_sizes(63) == [63]                               # never compacted
  assert R.compaction_sizes(16, 2, 4) == [16, 4]
  assert R.compaction_sizes(1) == [1]


SCRIPT = textwrap.dedent("""
    import json
    import jax, jax.numpy as jnp, numpy as np
    from jaxwalk.sim import rollout as R
    from jaxwalk.search import sharding
    from jaxwalk.sim.robot import load_robot

    assert jax.device_count() == 2, jax.devices()
    robot = load_robot("coman")
    nat = json.load(open("robots/coman/params/natural.json"))
    x0 = np.array([nat["params"][n] for n in robot.space.names])
    lo, hi = robot.space.lower, robot.space.upper
    rng = np.random.default_rng(0)
    x = jnp.asarray(np.clip(x0 + rng.normal(0, 0.15, (16, 20)) * (hi - lo), lo, hi), jnp.float32)
    n = robot.steps(4.0)
    ground, push = R.flat_ground(), jnp.zeros((16,), jnp.float32)
    runs = {"plain": R._simulate_fn(robot, n, "lanes", compact_min=10**9),
            "compacted": R._simulate_fn(robot, n, "lanes", compact_min=4),
            "compacted on 2 devices": sharding.shard_batch(
                R._simulate_fn(robot, n, "lanes", sync_axis=sharding.AXIS, compact_min=4),
                sharding.make_mesh(2))}
    out = {}
    for name, f in runs.items():
      m = R.metrics(robot, f(x, ground, push), 4.0, jnp.float32(0.0), False)
      out[name] = {k: np.asarray(v).tolist() for k, v in m._asdict().items()}
    out["steps of 4 s"] = n
    print("RESULT " + json.dumps(out))
""")


@pytest.fixture(scope="module")
def walks():
  env = dict(os.environ, XLA_FLAGS="--xla_force_host_platform_device_count=2",
             JAX_PLATFORMS="cpu")
  root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
  p = subprocess.run([sys.executable, "-c", SCRIPT], capture_output=True, text=True, env=env,
                     cwd=root, timeout=900)
  assert p.returncode == 0, p.stderr[-3000:]
  line = next(l for l in p.stdout.splitlines() if l.startswith("RESULT "))
  out = json.loads(line[7:])
  n = out.pop("steps of 4 s")
  return n, {k: {f: np.asarray(v) for f, v in d.items()} for k, d in out.items()}


def test_the_batch_shrinks_with_walks_still_walking(walks):
  n, walks = walks
  steps = walks["plain"]["steps"]
  assert 1 <= np.sum(steps == n) <= 4             # walks that reach the end, in the small batch
  assert np.sum(steps < n) >= 12                  # the others fell before (so it shrank)


@pytest.mark.parametrize("name", ["compacted", "compacted on 2 devices"])
def test_compacted_walks_are_the_walks(walks, name):
  plain, got = walks[1]["plain"], walks[1][name]
  for key in ("steps", "fell", "diverged", "stage"):
    np.testing.assert_array_equal(got[key], plain[key], err_msg=key)
  for key in plain:
    np.testing.assert_allclose(got[key], plain[key], rtol=1e-4, atol=1e-6, err_msg=key)
