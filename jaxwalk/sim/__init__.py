"""The simulation: the multibody engines (planar articulated-body algorithm, MJX as the
reference), a robot loaded once as arrays (robot), the walker's pure step and the rollout
(a lax.scan over it, batched, with early stop)."""
