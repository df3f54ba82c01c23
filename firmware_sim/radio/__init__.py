"""Emulated nRF24L01+ radios (RF24 library semantics) and the air between them.

``Air`` carries frames between ``Nrf24Chip`` instances through a loss model (``loss``); timing
comes from the datasheet (``timing``); see PROTOCOL.md §1.  Typical wiring::

    air = Air(rng, "ge:p_good=0.01,p_bad=0.95,good_ms=450,bad_ms=50")
    drone = Nrf24Chip(sched, air, RadioConfig(), name="drone")
    ground = Nrf24Chip(sched, air, RadioConfig(), name="ground")
    drone.open_writing_pipe(b"QGND1")
    ground.open_reading_pipe(1, b"QGND1"); ground.start_listening()

    def drone_loop():                      # sched.spawn(drone_loop())
        ok = yield from drone.write(l_packet)
        while drone.available():
            pwm = drone.read()             # the ACK payload, if one came back

    def ground_loop():                     # sched.spawn(ground_loop())
        while True:
            yield ground.rx_signal
            while ground.available():
                packet = ground.read()
            ground.write_ack_payload(1, pwm_payload)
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
