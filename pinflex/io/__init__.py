"""File formats: robot packages (flex.toml, robot.yaml), URDF facts, matrix files."""
