"""CMA-ES's default parameters as the optimizer uses them (search/optimizer.py,
exact_default_params): the recombination weights of Hansen's CMA-ES tutorial,
w'_i = ln((lambda + 1) / 2) - ln i, the positive ones (the best mu = lambda / 2) normalized to
sum 1, and mu_eff = (sum of the positive w')^2 / (sum of their squares), each the float32
nearest its exact value.  Rounded once from float64 they are the same bits in every process
on every machine, so a generation's program (whose constants they are) keeps its
compile-cache key from one GPU call to the next."""

import math

import jax.numpy as jnp
import numpy as np
from evosax.algorithms import CMA_ES

from jaxwalk.search.optimizer import exact_default_params


def test_weights_and_mu_eff_are_the_exact_values_rounded_once():
  lam = 100
  params = exact_default_params(CMA_ES(population_size=lam, solution=jnp.zeros(20)))
  w = np.asarray(params.weights)
  assert w.dtype == np.float32 and w.shape == (lam,)
  prime = [math.log((lam + 1) / 2) - math.log(i) for i in range(1, lam + 1)]
  positive = prime[:lam // 2]
  assert all(x > 0 for x in positive) and all(x < 0 for x in prime[lam // 2:])
  total = sum(positive)
  assert np.array_equal(w[:lam // 2], np.array([x / total for x in positive], np.float32))
  assert (w[lam // 2:] < 0).all()
  assert np.float32(params.mu_eff) == np.float32(total ** 2 / sum(x * x for x in positive))
  # the learning rates keep the dtypes evosax gives them
  assert np.asarray(params.c_mu).dtype == np.float32 and isinstance(params.std_min, float)
