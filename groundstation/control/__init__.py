"""Controller design and the control law run in the ground station loop."""
