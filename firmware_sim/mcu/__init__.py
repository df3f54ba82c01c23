"""The two Arduinos of the KTH-style vehicle: the drone's flight MCU and the ground bridge.

``drone`` (loop, ACK-payload PWM, watchdog failsafe), ``failsafe`` (pure arming/failsafe rules),
``ack_decoder`` (PWM payloads or counted rejects), ``state_source`` (what the drone reports),
``stage_machine`` (the ground MCU's L/Q pairing), ``ack_slot`` (one queued ACK payload) and
``ground`` (the radio ↔ serial bridge).
"""

from firmware_sim.mcu.ack_decoder import REJECT_CAUSES, AckPayloadDecoder
from firmware_sim.mcu.ack_slot import AckPayloadSlot
from firmware_sim.mcu.drone import DRONE_TO_GROUND, DroneConfig, DroneMcu
from firmware_sim.mcu.failsafe import ASCII_ARM_HOLD_US, FailsafeRecord, LinkFailsafe
from firmware_sim.mcu.ground import GroundConfig, GroundMcu
from firmware_sim.mcu.stage_machine import StageMachine
from firmware_sim.mcu.state_source import StateReport, StateSource, TruthStateSource

__all__ = [
    "ASCII_ARM_HOLD_US", "DRONE_TO_GROUND", "REJECT_CAUSES", "AckPayloadDecoder",
    "AckPayloadSlot", "DroneConfig", "DroneMcu", "FailsafeRecord", "GroundConfig", "GroundMcu",
    "LinkFailsafe", "StageMachine", "StateReport", "StateSource", "TruthStateSource",
]
