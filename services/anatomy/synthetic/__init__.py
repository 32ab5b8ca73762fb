"""Ground truth for simulation and tests: subjects, virtual cameras, the default patient."""
