"""Eye-head recordings: loading, repair, resampling, synthetic participants and live sources."""
