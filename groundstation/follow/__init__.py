"""Following a test car: what the car's CAN bus says (:mod:`.measurements`), the car's state
fused from it, the follow reference and the gimbal's pointing, sent to a MAVLink vehicle."""
