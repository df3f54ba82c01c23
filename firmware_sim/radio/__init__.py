"""Emulated nRF24L01+ radios (RF24 library semantics) and the air between them.

``Air`` carries frames between ``Nrf24Chip`` instances through a loss model (``loss``); timing
comes from the datasheet (``timing``).  See PROTOCOL.md §1.
"""

from firmware_sim.radio.air import Air
from firmware_sim.radio.chip import Nrf24Chip, RadioStats, RadioUsageError
from firmware_sim.radio.loss import LossProcess, LossSpec, parse_loss
from firmware_sim.radio.rate import lq_cycle_time_us, max_loop_rate_hz, measure_lq_loop
from firmware_sim.radio.timing import RadioConfig, dead_link_write_time_us, write_time_us

__all__ = [
    "Air", "LossProcess", "LossSpec", "Nrf24Chip", "RadioConfig", "RadioStats",
    "RadioUsageError", "dead_link_write_time_us", "lq_cycle_time_us", "max_loop_rate_hz",
    "measure_lq_loop", "parse_loss", "write_time_us",
]
