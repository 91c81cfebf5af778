"""Live gaze sources behind one interface: LSL streams, Pupil Labs Neon over LSL, recording replay,
WebSocket push, and the simulated participant."""
