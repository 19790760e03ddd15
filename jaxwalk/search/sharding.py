"""A batch of walks spread over every visible device (jax.sharding).

One Mesh with a single axis, 'particles', over the devices; a batch function
f(params (B, 20), ground, push (B,)[, walking (B,)]) -> pytree with leading axis B (rollout._simulate_fn,
rollout._record_fn) runs under shard_map, each device on its B / n walks, so no device waits
for another inside the time loop (each one stops early once its own walks have ended).
Batches are padded to a multiple of the device count with copies of their last walk and the
padding is dropped from the result.  Everything else (the CMA-ES state, the fitness) stays
replicated.  One device is a 1-device mesh: the same code path.

Across hosts (jax.distributed.initialize before anything else, see the README), jax.devices()
lists every host's devices and the mesh spans them all.
"""

from __future__ import annotations

import os

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P

AXIS = "particles"
DEVICES_ENV = "JAXWALK_DEVICES"   # default device count when none is asked for
DISTRIBUTED_ENV = "JAXWALK_DISTRIBUTED"
CPU_DEVICES_ENV = "JAXWALK_CPU_DEVICES"   # host devices the CLI makes
HOST_COUNT_FLAG = "--xla_force_host_platform_device_count"


def _count_from_env(name: str) -> int | None:
  """The device count $name gives, None where it is unset or empty."""
  text = os.environ.get(name, "").strip()
  if not text:
    return None
  try:
    return int(text)
  except ValueError:
    raise ValueError(f"{name}={text!r}: expected a device count") from None


DEFAULT_CPU_DEVICES = 1   # host devices the CLI makes unless told (measured on 2 cores, below)


def use_cpu_cores(count: int | None = None) -> int | None:
  """Make XLA's host platform `count` devices (default $JAXWALK_CPU_DEVICES, else
  DEFAULT_CPU_DEVICES on a machine of that many cores or more), so that a generation's walks,
  sharded over the mesh, keep more cores busy.  On one host device XLA overlaps only a step's
  independent operations; two devices on a 2-core machine ran 1.10x-1.48x faster at batch
  100-1600 of walks that all walk, and a CoMan sweep generation 1.18x, synced (BENCHMARKS.md,
  "Every core a host device"), but since the batch shrinks as its walks end
  (rollout.COMPACT_FACTOR) one device runs a search generation faster: 44 s against 63 s
  for a sweep-like batch of 2000 walks (quartering; halving is faster still), real CoMan sweep generations ~100 s against ~400 s
  (BENCHMARKS.md, "Compaction"), so one is the default.  JAXWALK_CPU_DEVICES=2 asks for two.
  Must run before jax creates its backends (the CLI calls it first); afterwards, or where
  XLA_FLAGS already sets the count, it changes nothing and returns None.  On a GPU machine
  the host devices exist beside the GPUs and jax.devices() still lists the GPUs."""
  from jax._src import xla_bridge
  flags = os.environ.get("XLA_FLAGS", "")
  if HOST_COUNT_FLAG in flags or xla_bridge.backends_are_initialized():
    return None
  if count is None:
    count = _count_from_env(CPU_DEVICES_ENV)
    if count is None:
      count = DEFAULT_CPU_DEVICES if (os.cpu_count() or 1) >= DEFAULT_CPU_DEVICES else 1
  if count < 1:
    raise ValueError(f"{CPU_DEVICES_ENV}={count}: expected at least 1 device")
  if count == 1:
    return None
  os.environ["XLA_FLAGS"] = f"{flags} {HOST_COUNT_FLAG}={count}".strip()
  return count


def init_distributed() -> bool:
  """jax.distributed.initialize() when $JAXWALK_DISTRIBUTED is 1: one process per host, all
  running the same command (see the README).  The coordinator comes from
  $JAXWALK_COORDINATOR (host:port), $JAXWALK_NUM_PROCESSES and $JAXWALK_PROCESS_ID when
  set, else from the cluster (SLURM, Open MPI, ...), as jax detects it.  Must run before
  anything else touches jax's devices.  Returns whether it initialized."""
  if os.environ.get(DISTRIBUTED_ENV, "").strip() not in ("1", "true", "yes"):
    return False
  kwargs = {}
  if os.environ.get("JAXWALK_COORDINATOR"):
    kwargs = dict(coordinator_address=os.environ["JAXWALK_COORDINATOR"],
                  num_processes=int(os.environ["JAXWALK_NUM_PROCESSES"]),
                  process_id=int(os.environ["JAXWALK_PROCESS_ID"]))
  jax.distributed.initialize(**kwargs)
  return True


def device_count(devices: int | None = None) -> int:
  """How many devices a run uses: `devices`, else $JAXWALK_DEVICES, else all visible."""
  available = jax.device_count()
  if devices is None:
    devices = _count_from_env(DEVICES_ENV)
    if devices is None:
      return available
  if not 1 <= devices <= available:
    raise ValueError(f"{devices} devices asked for, {available} visible "
                     f"({jax.devices()[0].platform})")
  return devices


def make_mesh(devices: int | None = None) -> Mesh:
  """A 1-axis mesh ('particles') over the first `devices` devices (default: see device_count)."""
  n = device_count(devices)
  return Mesh(np.asarray(jax.devices()[:n]), (AXIS,))


def replicated(mesh: Mesh) -> NamedSharding:
  return NamedSharding(mesh, P())


def batch_sharding(mesh: Mesh) -> NamedSharding:
  return NamedSharding(mesh, P(AXIS))


def padded_size(batch: int, mesh: Mesh) -> int:
  n = mesh.size
  return -(-batch // n) * n


def shard_batch(fn, mesh: Mesh):
  """fn(params (B, 20), ground, push (B,)[, walking (B,)]) -> pytree (B, ...), run over the mesh.

  The ground is one for the batch (scalar fields) or one per walk (fields (B,)), which is
  then split over the devices with the walks, as walking is (rollout._simulate_fn).
  Traceable (call it inside jit).  The result has the same leading size B as the input.
  """
  on_mesh = batch_sharding(mesh)

  def run(params, ground, push, walking=None):
    b = params.shape[0]
    per_walk = jnp.ndim(ground.height) == 1
    pad = padded_size(b, mesh) - b
    grow = lambda a: jnp.concatenate([a, jnp.broadcast_to(a[-1:], (pad,) + a.shape[1:])])
    walks = (params, push) if walking is None else (params, push, walking)
    if pad:
      walks = tuple(grow(a) for a in walks)
      if per_walk:
        ground = jax.tree_util.tree_map(grow, ground)
    walks = tuple(jax.lax.with_sharding_constraint(a, on_mesh) for a in walks)
    g_spec = P(AXIS) if per_walk else P()
    specs = (P(AXIS), g_spec) + (P(AXIS),) * (len(walks) - 1)
    sharded = jax.shard_map(fn, mesh=mesh, in_specs=specs, out_specs=P(AXIS),
                            # mjx's internals carry no varying-axis annotations; every output
                            # is per walk anyway (out_specs P(AXIS)), so the check adds nothing.
                            check_vma=False)
    out = sharded(walks[0], ground, *walks[1:])
    return jax.tree_util.tree_map(lambda a: a[:b], out) if pad else out

  return run
