"""Brace kinematics, safety envelope, device interface and the simulated brace."""
