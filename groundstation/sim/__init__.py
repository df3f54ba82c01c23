"""The embedded default vehicle: the only place the ground station wires in firmware_sim."""
