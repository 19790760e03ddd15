"""The model's equations (docs/model.md): Hill muscles, muscle geometry, reflexes, gait
state, sensory delays, actuators, ground contact, trunk and arm control, walk initiation,
metabolic energy, fitness and falling.  Pure JAX functions of arrays and NamedTuple
parameters; nothing here knows a robot folder, a file or an engine."""
