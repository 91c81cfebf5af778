"""viser scenes and per-client roles (participant, experimenter)."""
