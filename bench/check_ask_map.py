"""CMA-ES ask of 20 runs: lax.map against vmap, 30 generations, must be bit-identical
(optimizer._ask on CPU).  python bench/check_ask_map.py"""
import jax, jax.numpy as jnp, numpy as np
from evosax.algorithms import CMA_ES
es = CMA_ES(population_size=100, solution=jnp.zeros(20))
p = es.default_params.replace(std_init=jnp.float32(0.1))
R = 20
keys = jax.vmap(jax.random.PRNGKey)(jnp.arange(R))
st = jax.vmap(lambda k: es.init(k, jnp.full(20, 0.5), p))(keys)
# a few generations so C is not the identity
def gen(st, keys, use_map):
  ka = jax.vmap(lambda k: jax.random.fold_in(k, 1))(keys)
  if use_map:
    pop, st2 = jax.lax.map(lambda a: es.ask(a[0], a[1], p), (ka, st))
  else:
    pop, st2 = jax.vmap(lambda k, s: es.ask(k, s, p))(ka, st)
  f = jnp.sum((pop - 0.3) ** 2 * jnp.arange(1, 21), -1)
  st3, _ = jax.vmap(lambda k, x, y, s: es.tell(k, x, y, s, p))(ka, pop, f, st2)
  return pop, st3
gv = jax.jit(lambda s, k: gen(s, k, False)); gm = jax.jit(lambda s, k: gen(s, k, True))
sv = sm = st
for g in range(30):
  kk = jax.vmap(lambda k: jax.random.fold_in(k, g))(keys)
  pv, sv = gv(sv, kk); pm, sm = gm(sm, kk)
  d = float(jnp.max(jnp.abs(pv - pm)))
  if d: print("gen", g, "pop differs by", d); break
else: print("30 generations bit-identical; max |C diff|", float(jnp.max(jnp.abs(sv.C - sm.C))))
