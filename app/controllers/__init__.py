"""Controllers that turn gaze into head motion: families, registry, training, checkpoints."""
