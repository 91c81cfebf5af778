"""Simulation screening: autoregressive rollouts and their metrics."""
