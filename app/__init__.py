"""neckstudy: run and score user studies of gaze-driven neck-exoskeleton controllers."""
