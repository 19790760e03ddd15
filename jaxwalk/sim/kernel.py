"""The walker step as one GPU kernel: K steps of a block of walks per launch (Pallas).

On a GPU the XLA engine runs a step as ~26 kernel launches of tiny work, so a step costs
~70 us whatever the batch (BENCHMARKS.md).  Here one Pallas program owns a block of BLOCK
walks and runs a chunk of K steps in a `fori_loop` inside one launch: the walker state
lives in registers, the sensor delay lines in the kernel's memory (global memory, cached),
and nothing leaves the kernel until the chunk ends.  rollout.py's early stop is kept: the
chunk loop stops once every walk of the batch has ended, and a fallen walk stays frozen
inside the chunk as walker.step freezes it.

The kernel runs walker.step itself, so a model change is written once.  Triton lowers
only arrays whose size is a power of 2 and few data-movement operations, while the step
works on short per-walk vectors (14 dofs, 22 muscles, 36 sensor signals).  So the step's
jaxpr for ONE walk is evaluated by a small interpreter (`_Lanes`) that keeps every element
of every per-walk array apart: each element is a constant (numpy, folded at trace time), a
scalar shared by the batch (the step counter and what follows from it) or a (BLOCK,) vector
holding that element for each walk of the block.  Data movement (slices, reshapes,
gathers and scatters at constant indices) then only moves elements and emits nothing;
arithmetic becomes one (BLOCK,) operation per element; `select_n` on a constant
predicate picks a branch at trace time.  The delay line is the one array indexed at run
time (at the shared slot k mod length): its reads and its write become loads and stores
of the kernel's delay buffer at that row.  Triton's lowering lacks `round`, which becomes
floor arithmetic.

Engines (robot.toml [sim] engine, or JAXWALK_ENGINE, see assembly/config.py):
  pallas   this kernel (Triton on a GPU; Pallas interpret mode on a CPU, slow to compile:
           the suite checks the interpreter on NumPy lanes, numpy_chunk)
  unroll   the XLA engine with the chunk's scan unrolled UNROLL steps, so XLA may fuse
           across step boundaries (fewer launches per step; the JAX-native fallback,
           rollout._simulate_fn)
Both use the planar physics.  JAXWALK_KERNEL="block=32,k=500,warps=1" tunes the kernel.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import os
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax
from jax.experimental import pallas as pl

from jaxwalk.sim import walker

BLOCK = 32       # walks per program (a warp's width: one lane per walk)
K_STEPS = 500    # steps per launch (rollout.CHUNK: the early-stop granularity)
NUM_WARPS = 1
UNROLL = 8       # steps per unrolled scan iteration of the "unroll" engine


@dataclasses.dataclass(frozen=True)
class KernelConfig:
  block: int = BLOCK
  k_steps: int = K_STEPS
  num_warps: int = NUM_WARPS
  num_stages: int = 1
  interpret: bool | None = None   # None: on a CPU backend


def kernel_config() -> KernelConfig:
  """The defaults, overridden by JAXWALK_KERNEL="block=64,k=250,warps=2,stages=1"."""
  text = os.environ.get("JAXWALK_KERNEL", "")
  keys = {"block": "block", "k": "k_steps", "warps": "num_warps", "stages": "num_stages"}
  kw = {}
  for item in filter(None, text.split(",")):
    name, _, value = item.partition("=")
    if name not in keys:
      raise ValueError(f"JAXWALK_KERNEL: unknown key {name!r} (one of {', '.join(keys)})")
    kw[keys[name]] = int(value)
  return KernelConfig(**kw)


# -- the per-walk step as a jaxpr ---------------------------------------------------------
@contextlib.contextmanager
def _no_fences():
  """planar.fence is an XLA-CPU fusion barrier (a dynamic index per walk); a kernel needs
  none, and its run-time index would be the one thing the interpreter cannot place."""
  old = os.environ.get("JAXWALK_FENCES")
  os.environ["JAXWALK_FENCES"] = ""
  try:
    yield
  finally:
    if old is None:
      del os.environ["JAXWALK_FENCES"]
    else:
      os.environ["JAXWALK_FENCES"] = old


@functools.lru_cache(maxsize=None)
def _example(robot):
  """One walk's initial state, params and ground as NumPy values (their shapes and dtypes
  are what matters), computed now even when called inside a trace."""
  from jaxwalk.assembly.params import as_reflex_params
  from jaxwalk.model.contact import flat_ground
  with jax.ensure_compile_time_eval():
    p = as_reflex_params(jnp.asarray(robot.space.gh10, jnp.float32))
    out = walker.init(robot, p), p, flat_ground()
  return jax.tree_util.tree_map(np.asarray, out)


@functools.lru_cache(maxsize=None)
def step_jaxpr(robot, n_steps: int):
  """ClosedJaxpr of walker.step for one walk: (state, params, ground, k) -> next state."""
  s, p, g = _example(robot)
  fn = lambda s, p, g, k: walker.step(robot, p, s, g, k, n_steps)[0]
  with _no_fences():
    return jax.make_jaxpr(fn)(s, p, g, jnp.int32(0))


# -- the lane interpreter -----------------------------------------------------------------
class _Lazy:
  """A delay-line load, emitted when something first reads it (most are never read:
  delay.read takes a whole row per delay class and keeps each signal from one)."""
  __slots__ = ("fn", "val")

  def __init__(self, fn):
    self.fn, self.val = fn, None

  def get(self):
    if self.val is None:
      self.val = self.fn()
    return self.val


class DelayRef(NamedTuple):
  """The delay line of a block: ref (length, n_signals, BLOCK) in the kernel's memory."""
  ref: object
  length: int
  width: int


def _const(e) -> bool:
  return isinstance(e, np.generic)


def _all_const(v) -> bool:
  return isinstance(v, np.ndarray) and all(_const(e) for e in v.flat)


def _obj(arr) -> np.ndarray:
  """An object array of numpy scalars (each keeps its dtype)."""
  arr = np.asarray(arr)
  out = np.empty(arr.shape, object)
  for idx in np.ndindex(arr.shape):
    out[idx] = arr[idx]
  return out


def _np(v, dtype) -> np.ndarray:
  return np.asarray([e for e in v.flat], dtype).reshape(v.shape) if v.size else np.zeros(v.shape, dtype)


_EAGER = {}


def _eager(prim, args, params):
  """Evaluate a primitive on constants now, at trace time.  Memoized: warm_up() fills the
  memo outside any trace, so tracing the kernel (under jit or shard_map) computes none."""
  args = [np.asarray(a) for a in args]
  key = (prim.name, str(sorted(params.items(), key=lambda kv: kv[0])),
         tuple((a.dtype.str, a.shape, a.tobytes()) for a in args))
  if key not in _EAGER:
    with jax.ensure_compile_time_eval():
      out = prim.bind(*[jnp.asarray(a) for a in args], **params)
    _EAGER[key] = [np.asarray(o) for o in out] if prim.multiple_results else np.asarray(out)
  return _EAGER[key]


def _broadcasts(shapes, out) -> bool:
  try:
    return np.broadcast_shapes(*shapes, out) == tuple(out)
  except ValueError:
    return False


_CALLS = {"jit": "jaxpr", "pjit": "jaxpr", "closed_call": "call_jaxpr", "core_call": "call_jaxpr",
          "custom_jvp_call": "call_jaxpr", "custom_vjp_call": "call_jaxpr",
          "custom_vjp_call_jaxpr": "fun_jaxpr", "remat": "jaxpr", "checkpoint": "jaxpr"}
_REDUCE = {"reduce_sum": lax.add_p, "reduce_max": lax.max_p, "reduce_min": lax.min_p,
           "reduce_and": lax.and_p, "reduce_or": lax.or_p}


class _Lanes:
  """Evaluates a per-walk jaxpr with every array element apart (see the module docstring)."""

  def __init__(self, block: int, xp=jnp):
    self.block = block
    self.xp = xp   # jnp inside a kernel, np for the NumPy runner

  # elements
  def lane(self, e, dtype):
    """Element e as a (BLOCK,) array of dtype."""
    e = e.get() if isinstance(e, _Lazy) else e
    xp = self.xp
    if _const(e):
      return xp.full((self.block,), e, dtype)
    e = e.astype(dtype) if e.dtype != dtype else e
    return e if e.shape == (self.block,) else xp.broadcast_to(e, (self.block,))

  def _bind(self, prim, params, elems, dtypes):
    vals = [e.get() if isinstance(e, _Lazy) else e for e in elems]
    if all(_const(v) for v in vals):
      return np.asarray(_fold(prim, params, vals, dtypes))[()]
    if self.xp is np:
      return _numpy_op(prim.name, params, vals, dtypes)
    shape = (self.block,) if any(not _const(v) and v.ndim == 1 for v in vals) else ()
    xs = []
    for v, d in zip(vals, dtypes):
      if _const(v):
        v = jnp.full(shape, v, d)
      elif v.shape != shape:
        v = jnp.broadcast_to(v, shape)
      xs.append(v)
    out = prim.bind(*xs, **params)
    return out

  def elementwise(self, prim, params, ins, dtypes, out_shape):
    ins = [np.broadcast_to(x, out_shape) for x in ins]
    out = np.empty(out_shape, object)
    for idx in np.ndindex(out_shape):
      out[idx] = self._bind(prim, params, [x[idx] for x in ins], dtypes)
    return out

  # the jaxpr
  def run(self, jaxpr, consts, args):
    env = {}

    def read(a):
      if isinstance(a, jax.extend.core.Literal):
        return _obj(np.asarray(a.val, a.aval.dtype))
      return env[a]

    for v, c in zip(jaxpr.constvars, consts):
      env[v] = _obj(c)
    for v, a in zip(jaxpr.invars, args):
      env[v] = a
    for eqn in jaxpr.eqns:
      outs = self.apply(eqn, [read(a) for a in eqn.invars])
      if not eqn.primitive.multiple_results:
        outs = [outs]
      for v, o in zip(eqn.outvars, outs):
        if isinstance(o, np.ndarray) and o.shape != v.aval.shape:
          raise AssertionError(f"kernel: {eqn.primitive.name} gave shape {o.shape} for {v.aval}")
        env[v] = o
    return [read(a) for a in jaxpr.outvars]

  def apply(self, eqn, ins):
    name, params = eqn.primitive.name, eqn.params
    in_dt = [v.aval.dtype for v in eqn.invars]
    out_avals = [v.aval for v in eqn.outvars]
    if name in _CALLS:
      inner = params[_CALLS[name]]
      if isinstance(inner, jax.extend.core.ClosedJaxpr):
        return self.run(inner.jaxpr, inner.consts, ins)
      return self.run(inner, (), ins)
    if any(isinstance(x, DelayRef) for x in ins):
      return self.delay_op(name, params, ins)
    if all(_all_const(x) for x in ins):
      return self.constant(eqn, ins, in_dt)
    fn = getattr(self, "p_" + name.replace("-", "_"), None)
    if fn is not None:
      return fn(params, ins, in_dt, out_avals)
    if len(out_avals) == 1 and not eqn.primitive.multiple_results and _broadcasts(
        [x.shape for x in ins], out_avals[0].shape):
      return self.elementwise(eqn.primitive, params, ins, in_dt, out_avals[0].shape)
    raise NotImplementedError(f"kernel: no lane rule for primitive {name} ({eqn}; operands "
                              f"{[getattr(x, 'shape', type(x)) for x in ins]}, avals {[v.aval for v in eqn.invars]})")

  def constant(self, eqn, ins, in_dt):
    fn = getattr(self, "p_" + eqn.primitive.name.replace("-", "_"), None)
    if fn is not None and eqn.primitive.name in _MOVES:
      return fn(eqn.params, ins, in_dt, [v.aval for v in eqn.outvars])
    out = _fold(eqn.primitive, eqn.params, [_np(x, d) for x, d in zip(ins, in_dt)], in_dt)
    return [_obj(o) for o in out] if eqn.primitive.multiple_results else _obj(out)

  # data movement: elements move, nothing is emitted
  def p_reshape(self, params, ins, dt, out):
    return ins[0].reshape(params["new_sizes"])

  def p_squeeze(self, params, ins, dt, out):
    return ins[0].reshape(out[0].shape)

  def p_expand_dims(self, params, ins, dt, out):
    return ins[0].reshape(out[0].shape)

  def p_broadcast_in_dim(self, params, ins, dt, out):
    shape, dims = params["shape"], params["broadcast_dimensions"]
    x = ins[0]
    expanded = [1] * len(shape)
    for i, d in enumerate(dims):
      expanded[d] = x.shape[i]
    return np.array(np.broadcast_to(x.reshape(expanded), shape))

  def p_slice(self, params, ins, dt, out):
    strides = params["strides"] or (1,) * len(params["start_indices"])
    return ins[0][tuple(slice(s, l, st) for s, l, st in
                        zip(params["start_indices"], params["limit_indices"], strides))]

  def p_concatenate(self, params, ins, dt, out):
    return np.concatenate(ins, axis=params["dimension"])

  def p_stack(self, params, ins, dt, out):
    return np.stack(ins, axis=params["axis"])

  def p_transpose(self, params, ins, dt, out):
    return np.transpose(ins[0], params["permutation"])

  def p_rev(self, params, ins, dt, out):
    return np.flip(ins[0], params["dimensions"])

  def p_copy(self, params, ins, dt, out):
    return ins[0]

  p_copy_p = p_copy

  def p_split(self, params, ins, dt, out):
    cuts = np.cumsum(params["sizes"])[:-1]
    return list(np.split(ins[0], cuts, axis=params["axis"]))

  def _moved(self, prim, params, operand, consts):
    """Where each output element of a constant-index movement comes from: the primitive
    run on the element numbers of its operand."""
    idx = np.arange(operand.size, dtype=np.int32).reshape(operand.shape)
    src = _eager(prim, [idx] + consts, params)
    return operand.reshape(-1)[np.asarray(src, np.int64)]

  def p_gather(self, params, ins, dt, out):
    operand, indices = ins
    if not _all_const(indices):
      raise NotImplementedError("kernel: gather at run-time indices")
    return self._moved(lax.gather_p, params, operand, [_np(indices, dt[1])])

  def p_dynamic_slice(self, params, ins, dt, out):
    operand, *starts = ins
    if not all(_all_const(s) for s in starts):
      raise NotImplementedError("kernel: dynamic_slice at a run-time index of a per-walk array")
    return self._moved(lax.dynamic_slice_p, params, operand, [_np(s, d) for s, d in zip(starts, dt[1:])])

  def p_dynamic_update_slice(self, params, ins, dt, out):
    operand, update, *starts = ins
    if not all(_all_const(s) for s in starts):
      raise NotImplementedError("kernel: dynamic_update_slice at a run-time index of a per-walk array")
    n = operand.size
    a = np.arange(n, dtype=np.int32).reshape(operand.shape)
    b = np.arange(n, n + update.size, dtype=np.int32).reshape(update.shape)
    src = _eager(lax.dynamic_update_slice_p, [a, b] + [_np(s, d) for s, d in zip(starts, dt[2:])], params)
    return np.concatenate([operand.reshape(-1), update.reshape(-1)])[np.asarray(src, np.int64)]

  def _scattered(self, prim, what, params, ins, dt, combine):
    """A scatter at constant indices as element moves: update j lands where a one-hot of
    it lands through `prim`, and `combine(old, new)` makes the element there."""
    operand, indices, updates = ins
    if not _all_const(indices):
      raise NotImplementedError(f"kernel: {what} at run-time indices")
    idx = _np(indices, dt[1])
    res = np.array(operand)
    flat = res.reshape(-1)
    for j in range(updates.size):
      hot = np.zeros(updates.shape, dt[2])
      hot.reshape(-1)[j] = 1
      where = np.flatnonzero(_eager(prim, [np.zeros(operand.shape, dt[0]), idx, hot], params))
      for q in where:   # none if dropped (out of bounds)
        flat[q] = combine(flat[q], updates.reshape(-1)[j])
    return res

  def p_scatter_add(self, params, ins, dt, out):
    add = lambda old, new: self._bind(lax.add_p, {}, [old, new], [dt[0], dt[2]])
    return self._scattered(lax.scatter_add_p, "scatter-add", params, ins, dt, add)

  def p_scatter(self, params, ins, dt, out):
    # x.at[idx].set(u): the honest torques place the soft-limit torques among the actuators so.
    return self._scattered(lax.scatter_p, "scatter", params, ins, dt, lambda old, new: new)

  # selection, reductions, rewrites
  def p_select_n(self, params, ins, dt, out):
    shape = out[0].shape
    pred, *cases = [np.broadcast_to(x, shape) for x in ins]
    res = np.empty(shape, object)
    for idx in np.ndindex(shape):
      p, cs = pred[idx], [c[idx] for c in cases]
      if _const(p):
        res[idx] = cs[int(p)]
      elif all(c is cs[0] for c in cs):
        res[idx] = cs[0]
      else:
        res[idx] = self._bind(lax.select_n_p, {}, [p] + cs, dt)
    return res

  def _reduce(self, name, params, ins, dt, out):
    prim = _REDUCE[name]
    x = ins[0]
    axes = tuple(params["axes"])
    moved = np.moveaxis(x, axes, tuple(range(x.ndim - len(axes), x.ndim)))
    moved = moved.reshape(moved.shape[:x.ndim - len(axes)] + (-1,))
    res = np.empty(moved.shape[:-1], object)
    for idx in np.ndindex(res.shape):
      items = list(moved[idx])
      acc = items[0]
      for e in items[1:]:
        acc = self._bind(prim, {}, [acc, e], [dt[0], dt[0]])
      res[idx] = acc
    return res

  def p_reduce_sum(self, params, ins, dt, out):
    return self._reduce("reduce_sum", params, ins, dt, out)

  def p_reduce_max(self, params, ins, dt, out):
    return self._reduce("reduce_max", params, ins, dt, out)

  def p_reduce_min(self, params, ins, dt, out):
    return self._reduce("reduce_min", params, ins, dt, out)

  def p_reduce_and(self, params, ins, dt, out):
    return self._reduce("reduce_and", params, ins, dt, out)

  def p_reduce_or(self, params, ins, dt, out):
    return self._reduce("reduce_or", params, ins, dt, out)

  def p_round(self, params, ins, dt, out):
    """Triton lowers no round: floor arithmetic, to nearest even or away from zero."""
    even = params["rounding_method"] == lax.RoundingMethod.TO_NEAREST_EVEN

    def one(e):
      e = e.get() if isinstance(e, _Lazy) else e
      if _const(e):
        return np.asarray(np.round(e) if even else np.sign(e) * np.floor(np.abs(e) + 0.5), dt[0])[()]
      xp = self.xp
      if not even:
        return xp.sign(e) * xp.floor(xp.abs(e) + 0.5)
      r = xp.floor(e + 0.5)
      odd = (r - 2.0 * xp.floor(0.5 * r)) != 0.0
      return xp.where((r - e == 0.5) & odd, r - 1.0, r)

    res = np.empty(ins[0].shape, object)
    for idx in np.ndindex(ins[0].shape):
      res[idx] = one(ins[0][idx])
    return res

  # the delay line, in the kernel's memory
  def delay_op(self, name, params, ins):
    line = ins[0]
    if name == "dynamic_slice" and isinstance(line, DelayRef):
      row_v, col_v = ins[1], ins[2]
      if not _all_const(col_v) or int(col_v[()]) != 0 or tuple(params["slice_sizes"]) != (1, line.width):
        raise NotImplementedError("kernel: the delay line is read by whole rows only")
      row = _Lazy(lambda: self._row(row_v[()], line.length))
      res = np.empty((1, line.width), object)
      for j in range(line.width):
        res[0, j] = _Lazy(lambda j=j: self._load(line.ref, row.get(), j))
      return res
    if name == "dynamic_update_slice" and isinstance(line, DelayRef):
      update, row_v, col_v = ins[1], ins[2], ins[3]
      if not _all_const(col_v) or int(col_v[()]) != 0 or update.shape != (1, line.width):
        raise NotImplementedError("kernel: the delay line is written by whole rows only")
      row = self._row(row_v[()], line.length)
      # Reads of this step are at other rows (every delay is 1 .. length - 1 steps), so a
      # read emitted after this store still sees the value it would have seen before it.
      for j in range(line.width):
        line.ref[row, j, :] = self.lane(update[0, j], jnp.float32)
      return line
    raise NotImplementedError(f"kernel: the delay line goes through {name}")

  def _load(self, ref, row, j):
    x = ref[row, j, :]
    return x.copy() if self.xp is np else x   # a NumPy row is a view of the line

  def _row(self, e, length):
    e = e.get() if isinstance(e, _Lazy) else e
    if _const(e):
      return int(np.clip(e, 0, length - 1))
    return self.xp.clip(e, 0, length - 1)   # dynamic_slice clamps its start


_NUMPY = {
    "add": np.add, "sub": np.subtract, "mul": np.multiply, "neg": np.negative, "max": np.maximum,
    "min": np.minimum, "abs": np.abs, "sign": np.sign, "cos": np.cos, "sin": np.sin, "exp": np.exp,
    "log": np.log, "sqrt": np.sqrt, "tanh": np.tanh, "floor": np.floor, "ceil": np.ceil,
    "lt": np.less, "gt": np.greater, "le": np.less_equal, "ge": np.greater_equal, "eq": np.equal,
    "ne": np.not_equal, "and": np.bitwise_and, "or": np.bitwise_or, "not": np.invert,
    "is_finite": np.isfinite, "pow": np.power, "atan2": np.arctan2,
}


def _fold(prim, params, vals, dtypes):
  """A primitive on constants: by NumPy where it has the rule (fast), else by JAX now."""
  if prim.name in _NUMPY or prim.name in _NUMPY_MORE:
    out = _numpy_op(prim.name, params, vals, dtypes)
    return np.asarray(out, out.dtype if prim.name == "convert_element_type" else None)
  return _eager(prim, [np.asarray(v, d) for v, d in zip(vals, dtypes)], params)


_NUMPY_MORE = {"div", "rem", "select_n", "convert_element_type", "integer_pow", "clamp"}


def _numpy_op(name, params, vals, dtypes):
  """One lax primitive on NumPy lanes, in the operands' float32/int32/bool types."""
  xs = [np.asarray(v, d) for v, d in zip(vals, dtypes)]
  with np.errstate(all="ignore"):
    if name in _NUMPY:
      return _NUMPY[name](*xs)
    if name == "div":
      if np.issubdtype(dtypes[0], np.integer):
        return (np.sign(xs[0]) * np.sign(xs[1]) * (np.abs(xs[0]) // np.abs(xs[1]))).astype(dtypes[0])
      return np.divide(*xs)
    if name == "rem":
      return np.fmod(*xs)
    if name == "select_n":
      return np.choose(xs[0].astype(np.int32), xs[1:]) if len(xs) > 3 else np.where(xs[0], xs[2], xs[1])
    if name == "convert_element_type":
      return xs[0].astype(params["new_dtype"])
    if name == "integer_pow":
      y = params["y"]
      return np.power(xs[0], y) if y >= 0 else np.asarray(1.0, xs[0].dtype) / np.power(xs[0], -y)
    if name == "clamp":
      return np.clip(xs[1], xs[0], xs[2])
  raise NotImplementedError(f"kernel: no NumPy rule for {name}")


_MOVES = {"reshape", "squeeze", "expand_dims", "broadcast_in_dim", "slice", "concatenate", "stack",
          "transpose", "rev", "copy", "copy_p", "split"}


# -- packing: walks on the last axis ------------------------------------------------------
class _Leaf(NamedTuple):
  kind: str        # "f" float32 rows, "i" int32 rows (bool stored as 0/1)
  offset: int
  shape: tuple
  dtype: np.dtype


class Layout(NamedTuple):
  treedef: object
  leaves: tuple          # _Leaf per state leaf, None for the delay line
  delay_index: int       # position of the delay line among the leaves
  n_f: int
  n_i: int
  delay_shape: tuple     # (length, n_signals)


@functools.lru_cache(maxsize=None)
def layout(robot) -> Layout:
  s, _, _ = _example(robot)
  leaves, treedef = jax.tree_util.tree_flatten(s)
  delay_index = next(i for i, l in enumerate(leaves) if l is s.delay)
  out, n_f, n_i = [], 0, 0
  for i, l in enumerate(leaves):
    if i == delay_index:
      out.append(None)
      continue
    size = int(np.prod(l.shape))
    if l.dtype == jnp.float32:
      out.append(_Leaf("f", n_f, tuple(l.shape), np.dtype(l.dtype)))
      n_f += size
    else:
      out.append(_Leaf("i", n_i, tuple(l.shape), np.dtype(l.dtype)))
      n_i += size
  return Layout(treedef, tuple(out), delay_index, n_f, n_i, tuple(s.delay.shape))


def pack(lay: Layout, states) -> tuple:
  """Batched WalkerStates (leading axis B) -> (f32 (n_f, B), i32 (n_i, B), delay (L, S, B))."""
  leaves = jax.tree_util.tree_leaves(states)
  b = leaves[0].shape[0]
  rows = {"f": [], "i": []}
  for leaf, spec in zip(leaves, lay.leaves):
    if spec is None:
      continue
    rows[spec.kind].append(leaf.reshape(b, -1).T.astype(jnp.float32 if spec.kind == "f" else jnp.int32))
  cat = lambda r, d: jnp.concatenate(r, axis=0) if r else jnp.zeros((0, b), d)
  delay = jnp.moveaxis(leaves[lay.delay_index], 0, -1)
  return cat(rows["f"], jnp.float32), cat(rows["i"], jnp.int32), delay


def unpack(lay: Layout, sf, si, delay):
  b = sf.shape[-1]
  out = []
  for i, spec in enumerate(lay.leaves):
    if spec is None:
      out.append(jnp.moveaxis(delay, -1, 0))
      continue
    size = int(np.prod(spec.shape))
    src = sf if spec.kind == "f" else si
    out.append(src[spec.offset:spec.offset + size].T.reshape((b,) + spec.shape).astype(spec.dtype))
  return jax.tree_util.tree_unflatten(lay.treedef, out)


# -- the kernel ---------------------------------------------------------------------------
def _elems(values, shapes):
  """Flat (BLOCK,) rows -> one element array per leaf shape."""
  out, pos = [], 0
  for sh in shapes:
    size = int(np.prod(sh))
    arr = np.empty(size, object)
    for j in range(size):
      arr[j] = values[pos + j]
    out.append(arr.reshape(sh))
    pos += size
  return out


def _scalar(x):
  out = np.empty((), object)
  out[()] = x
  return out


def step_body(robot, n_steps: int, lanes: "_Lanes", line: DelayRef, param_rows, ground_rows):
  """The step of walker.step on a block, shared by the kernel and the NumPy runner.

  param_rows / ground_rows: (BLOCK,) rows of the walks' parameters and grounds; the carry
  is the list of (BLOCK,) rows of the state's float then integer leaves' elements, in leaf
  order (bool as int32 0/1).
  """
  closed = step_jaxpr(robot, n_steps)
  specs = layout(robot).leaves
  p_shapes = [tuple(l.shape) for l in jax.tree_util.tree_leaves(_example(robot)[1])]
  params = _elems(param_rows, p_shapes)
  ground = _elems(ground_rows, [()] * 5)
  xp = lanes.xp

  def split(carry):
    leaves, pos = [], 0
    for spec in specs:
      if spec is None:
        leaves.append(line)
        continue
      size = int(np.prod(spec.shape))
      items = carry[pos:pos + size]
      pos += size
      if spec.dtype == np.bool_:
        items = [x != 0 for x in items]
      leaves.append(_elems(items, [spec.shape])[0])
    return leaves

  def join(leaves):
    carry = []
    for spec, leaf in zip(specs, leaves):
      if spec is None:
        continue
      dt = xp.float32 if spec.kind == "f" else xp.int32
      src = xp.bool_ if spec.dtype == np.bool_ else spec.dtype
      carry += [lanes.lane(e, src).astype(dt) for e in leaf.reshape(-1)]
    return carry

  def body(k, carry):
    args = split(carry) + params + ground + [_scalar(k)]
    return join(lanes.run(closed.jaxpr, closed.consts, args))

  return body


def state_rows(specs, ref_f, ref_i):
  """The carry's rows read from the float and integer state blocks (refs or arrays)."""
  carry = []
  for spec in specs:
    if spec is None:
      continue
    src = ref_f if spec.kind == "f" else ref_i
    carry += [src[spec.offset + j, :] for j in range(int(np.prod(spec.shape)))]
  return carry


def store_rows(specs, carry, ref_f, ref_i):
  pos = 0
  for spec in specs:
    if spec is None:
      continue
    dst = ref_f if spec.kind == "f" else ref_i
    for j in range(int(np.prod(spec.shape))):
      dst[spec.offset + j, :] = carry[pos]
      pos += 1


def _n_params(robot) -> int:
  return sum(int(np.prod(np.shape(l))) for l in jax.tree_util.tree_leaves(_example(robot)[1]))


def _kernel_body(robot, n_steps: int, cfg: KernelConfig):
  lay = layout(robot)
  n_params = _n_params(robot)

  def kernel(k0_ref, p_ref, g_ref, sf_ref, si_ref, d_in_ref, sf_out, si_out, d_ref):
    del d_in_ref   # aliased to d_ref: the delay line is read and written there
    lanes = _Lanes(cfg.block)
    k0 = k0_ref[0]
    body = step_body(robot, n_steps, lanes, DelayRef(d_ref, *lay.delay_shape),
                     [p_ref[j, :] for j in range(n_params)], [g_ref[j, :] for j in range(5)])
    carry = lax.fori_loop(0, cfg.k_steps, lambda i, c: body(k0 + i, c),
                          state_rows(lay.leaves, sf_ref, si_ref))
    store_rows(lay.leaves, carry, sf_out, si_out)

  return kernel, n_params


def numpy_chunk(robot, n_steps: int, sf, si, delay, p_rows, g_rows, k0: int, k_steps: int):
  """The kernel's chunk run by the same interpreter on NumPy lanes (no compile): the check
  of the interpreter that the suite can afford on a CPU.  Arrays as chunk_fn's; returns
  (sf, si, delay) as new NumPy arrays."""
  lay = layout(robot)
  sf, si, delay = (np.array(x) for x in (sf, si, delay))
  block = sf.shape[-1]
  lanes = _Lanes(block, xp=np)
  body = step_body(robot, n_steps, lanes, DelayRef(delay, *lay.delay_shape),
                   list(np.asarray(p_rows, np.float32)), list(np.asarray(g_rows, np.float32)))
  carry = state_rows(lay.leaves, sf, si)
  for i in range(k_steps):
    carry = body(np.int32(k0 + i), carry)
  store_rows(lay.leaves, carry, sf, si)
  return sf, si, delay


@functools.lru_cache(maxsize=None)
def warm_up(robot, n_steps: int):
  """One interpreted step on NumPy lanes, outside any trace (fills _eager's memo)."""
  lay = layout(robot)
  s, p, g = _example(robot)
  states = jax.tree_util.tree_map(lambda a: np.asarray(a)[None], s)
  sf, si, d = pack(lay, states)
  p_rows = _param_rows(jax.tree_util.tree_map(lambda a: jnp.asarray(a)[None], p), 1)
  g_rows = jnp.stack([jnp.reshape(jnp.asarray(v, jnp.float32), (1,)) for v in g])
  numpy_chunk(robot, n_steps, sf, si, d, p_rows, g_rows, 0, 1)


def chunk_fn(robot, n_steps: int, batch: int, cfg: KernelConfig | None = None):
  """(k0 (1,) i32, params (20, B), ground (5, B), sf, si, delay) -> (sf, si, delay): K steps.

  B must be a multiple of cfg.block.
  """
  cfg = cfg or kernel_config()
  lay = layout(robot)
  warm_up(robot, n_steps)
  kernel, n_params = _kernel_body(robot, n_steps, cfg)
  blk = cfg.block
  if batch % blk:
    raise ValueError(f"batch {batch} is not a multiple of the block {blk}")
  interpret = jax.default_backend() == "cpu" if cfg.interpret is None else cfg.interpret
  length, width = lay.delay_shape
  rows = lambda n: pl.BlockSpec((n, blk), lambda i: (0, i))
  delay_spec = pl.BlockSpec((length, width, blk), lambda i: (0, 0, i))
  extra = {}
  if not interpret:
    from jax.experimental.pallas import triton as pltriton
    extra["compiler_params"] = pltriton.CompilerParams(num_warps=cfg.num_warps,
                                                       num_stages=cfg.num_stages)
  call = pl.pallas_call(
      kernel,
      out_shape=(jax.ShapeDtypeStruct((lay.n_f, batch), jnp.float32),
                 jax.ShapeDtypeStruct((lay.n_i, batch), jnp.int32),
                 jax.ShapeDtypeStruct((length, width, batch), jnp.float32)),
      grid=(batch // blk,),
      in_specs=[pl.BlockSpec((1,), lambda i: (0,)), rows(n_params), rows(5), rows(lay.n_f),
                rows(lay.n_i), delay_spec],
      out_specs=(rows(lay.n_f), rows(lay.n_i), delay_spec),
      input_output_aliases={3: 0, 4: 1, 5: 2},
      interpret=interpret, name="walker_chunk", **extra)
  return call


def _pad(x, batch):
  """Pad the walk axis (last) to `batch` with copies of the first walk."""
  n = x.shape[-1]
  if n == batch:
    return x
  return jnp.concatenate([x, jnp.repeat(x[..., :1], batch - n, axis=-1)], axis=-1)


@functools.lru_cache(maxsize=None)
def simulate_fn(robot, n_steps: int, cfg: KernelConfig | None = None):
  """jit(params (B, 20), ground, push (B,)[, walking (B,)]) -> final WalkerStates, as rollout._simulate_fn,
  with every chunk of cfg.k_steps steps one kernel launch."""
  from jaxwalk.assembly.params import as_reflex_params
  cfg = cfg or kernel_config()
  lay = layout(robot)
  warm_up(robot, n_steps)   # outside the jit below: the interpreter's constants, computed now
  n_chunks = -(-n_steps // cfg.k_steps)

  def run(params, ground, push, walking=None):
    b = params.shape[0]
    bp = -(-b // cfg.block) * cfg.block
    rp = as_reflex_params(params)
    states = walker.initial_states(robot, rp, push, walking)
    sf, si, delay = (_pad(x, bp) for x in pack(lay, states))
    p_rows = _pad(_param_rows(rp, b), bp)
    g_rows = _pad(jnp.stack([jnp.broadcast_to(jnp.asarray(x, jnp.float32), (b,)) for x in ground]), bp)
    call = chunk_fn(robot, n_steps, bp, cfg)
    alive = _alive_row(lay)

    def cond(c):
      sf, si, delay, i = c
      return (i < n_chunks) & jnp.any(si[alive, :b] != 0)

    def loop(c):
      sf, si, delay, i = c
      k0 = jnp.reshape(i * cfg.k_steps, (1,)).astype(jnp.int32)
      sf, si, delay = call(k0, p_rows, g_rows, sf, si, delay)
      return sf, si, delay, i + 1

    sf, si, delay, _ = lax.while_loop(cond, loop, (sf, si, delay, jnp.int32(0)))
    return unpack(lay, sf[:, :b], si[:, :b], delay[..., :b])

  return jax.jit(run)


def _param_rows(rp, b):
  """ReflexParams of (B,) fields -> (n, B) float32 rows in the jaxpr's leaf order."""
  leaves = jax.tree_util.tree_leaves(rp)
  rows = []
  for l in leaves:
    l = jnp.asarray(l, jnp.float32)
    rows.append(l.reshape(b, -1).T)
  return jnp.concatenate(rows, axis=0)


def _alive_row(lay: Layout) -> int:
  """The integer row of WalkerState.alive (a state whose leaves are their own indices)."""
  idx = jax.tree_util.tree_unflatten(lay.treedef, list(range(len(lay.leaves))))
  return lay.leaves[idx.alive].offset
