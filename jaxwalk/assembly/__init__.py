"""Building a robot from data: reading robot.toml and the human-scale tables (config),
dynamic scaling, the 20 open parameters and their bounds, the MJCF generator and the URDF
importer.  Depends on the model layer only."""
