"""The four VR tasks and the symbol wall: seeded dynamics, gaze hit tests, scoring."""
