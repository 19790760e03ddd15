"""Search: the CMA-ES generation as one jitted call (optimizer), the batch over devices
(sharding), orbax checkpoints, run folders with exact resume (run) and speed sweeps."""
