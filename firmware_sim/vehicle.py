"""The assembled Arduino vehicle: plant, drone MCU, the air, ground MCU and the USB serial line.

The single place where this vehicle is put together.  The laptop's side is :attr:`host`, a
:class:`protocol.transport.ByteTransport` that carries exactly the bytes a real USB serial port
to the ground Arduino would (PROTOCOL.md §4); the ground station needs nothing else.
"""

from __future__ import annotations

import numpy as np

from firmware_sim.estimation import thesis_design, zoh_design
from firmware_sim.mcu.ack_decoder import CounterMemory
from firmware_sim.mcu.drone import DroneConfig, DroneMcu
from firmware_sim.mcu.estimator_source import DEFAULT_RATE_CUTOFF_HZ, EstimatorStateSource
from firmware_sim.mcu.ground import GroundConfig, GroundMcu
from firmware_sim.mcu.state_source import TruthStateSource
from firmware_sim.plant import Plant
from firmware_sim.plant.spikes import SpikeSpec
from firmware_sim.radio import Air, Nrf24Chip, RadioConfig
from firmware_sim.scheduler import Scheduler, s_to_us
from firmware_sim.serial_line import SerialLine
from firmware_sim.vehicle_options import (  # noqa: F401 - this vehicle's, re-exported
    ESTIMATORS,
    N_STREAMS,
    STREAM_AIR,
    STREAM_SENSORS,
    STREAM_SERIAL,
    STREAM_SPIKES,
    spike_train,
)
from protocol.errors import ConfigError
from protocol.preset import VehicleParams

_KF_DESIGNS = {"kf": zoh_design, "kth-kf": thesis_design}


class ArduinoVehicle:
    """The KTH-style drone and its ground Arduino, on one scheduler.

    Parameters
    ----------
    scheduler : Scheduler
    params : VehicleParams
        The airframe preset (its ``rates.mcu_hz`` sets the drone loop).
    fmt : str
        State/PWM format on the radio, ``"binary"`` or ``"ascii"``.
    data_rate : str
        Air data rate, ``"250k"``, ``"1M"`` or ``"2M"``.
    loss : str
        The air's loss model (``--loss`` syntax, :func:`firmware_sim.radio.parse_loss`).
    seed : int
        Run seed; every random component gets its own ``SeedSequence`` child.
    failsafe_timeout_s : float
        No valid PWM for this long → motors off, FAILSAFE.
    baud : int
        Serial line rate.
    serial_byte_error_rate : float
        Probability that a serial byte is garbled.
    state12 : array_like (12,), optional
        Initial state; at rest at the origin by default.
    airborne : bool
        Start in the air, rotors at hover speed and the drone armed (scenarios that begin in
        flight); otherwise on the ground, disarmed.
    auth_key : bytes, optional
        32-byte key: the drone accepts only authenticated PWM payloads.
    counter_memory : CounterMemory, optional
        With ``auth_key``: the drone's EEPROM for the last accepted counter, kept across its
        reboots (:class:`protocol.pwm_key.AcceptedCounterStore`).
    mcu_hz : float, optional
        Override the preset's drone loop rate (loop-rate experiments).
    drone_compute_us, ground_packet_cost_us, ground_frame_cost_us : int, optional
        Override the MCUs' fixed processing costs (see :class:`DroneConfig`, :class:`GroundConfig`).
    estimator : str
        The drone's state source: ``"truth"`` (no sensors, the plant's state at the loop rate),
        ``"kf"`` (BNO055 + BMP280 + GNSS through our Kalman filter) or ``"kth-kf"`` (the same
        sensors through the thesis's filter); see
        :class:`~firmware_sim.mcu.estimator_source.EstimatorStateSource`.
    rate_cutoff_hz : float
        The estimator's Butterworth rate-filter cut-off (30 Hz; the thesis's 10 Hz costs most of
        the loop's phase margin, see ``DEFAULT_RATE_CUTOFF_HZ``).
    rig : str, optional
        Mount the airframe on the tuning rig with this axis free (``roll``, ``pitch``, ``yaw``,
        ``z``).
    spikes : SpikeSpec, optional
        Motor-current spikes (needs a preset flown with a power-train setup).
    """

    def __init__(self, scheduler: Scheduler, params: VehicleParams, *, fmt: str = "binary",
                 data_rate: str = "1M", loss: str = "none", seed: int = 0,
                 failsafe_timeout_s: float = 0.5, baud: int = 115_200,
                 serial_byte_error_rate: float = 0.0, state12=None, airborne: bool = False,
                 auth_key: bytes | None = None, mcu_hz: float | None = None,
                 drone_compute_us: int | None = None, ground_packet_cost_us: int | None = None,
                 ground_frame_cost_us: int | None = None, estimator: str = "kf",
                 rate_cutoff_hz: float = DEFAULT_RATE_CUTOFF_HZ, rig: str | None = None,
                 spikes: SpikeSpec | None = None, counter_memory: CounterMemory | None = None):
        if not failsafe_timeout_s > 0:
            raise ConfigError(f"failsafe timeout must be positive, got {failsafe_timeout_s!r} s",
                              source="vehicle", key="failsafe_timeout_s")
        self.scheduler = scheduler
        self.params = params
        self.fmt = fmt
        self.seed = seed
        streams = np.random.SeedSequence(seed).spawn(N_STREAMS)
        self.plant = Plant(params, state12=state12, hovering=airborne, on_ground=not airborne,
                           rig=rig, spikes=spike_train(spikes, params, streams[STREAM_SPIKES]))
        scheduler.add_world(self.plant)
        self.air = Air(np.random.default_rng(streams[STREAM_AIR]), loss)
        radio = RadioConfig.for_rate(data_rate)
        self.drone_radio = Nrf24Chip(scheduler, self.air, radio, name="drone")
        self.ground_radio = Nrf24Chip(scheduler, self.air, radio, name="ground")
        self.line = SerialLine(scheduler, baud, byte_error_rate=serial_byte_error_rate,
                               rng=np.random.default_rng(streams[STREAM_SERIAL]))
        loop_hz = mcu_hz if mcu_hz is not None else params.rates.mcu_hz
        if not loop_hz > 0:
            raise ConfigError(f"MCU rate must be positive, got {loop_hz!r}", source="vehicle",
                              key="mcu_hz")
        if estimator not in ESTIMATORS:
            raise ConfigError(f"unknown estimator {estimator!r} (choose from "
                              f"{', '.join(ESTIMATORS)})", source="vehicle", key="estimator")
        self.estimator = estimator
        if estimator == "truth":
            self.state_source = TruthStateSource(scheduler, self.plant, rate_hz=loop_hz)
        else:
            self.state_source = EstimatorStateSource(
                scheduler, self.plant.truth, streams[STREAM_SENSORS],
                design=_KF_DESIGNS[estimator](), airborne=airborne,
                gravity_m_s2=params.gravity_m_s2, rate_cutoff_hz=rate_cutoff_hz)
        drone_cfg = DroneConfig(
            period_us=round(1e6 / loop_hz), fmt=fmt,
            failsafe_timeout_us=s_to_us(failsafe_timeout_s), armed=airborne,
            vbat_v=params.battery_v, auth_key=auth_key,
            **({} if drone_compute_us is None else {"compute_us": drone_compute_us}))
        ground_costs = {k: v for k, v in (("packet_cost_us", ground_packet_cost_us),
                                          ("frame_cost_us", ground_frame_cost_us))
                        if v is not None}
        # the ground MCU boots first: listening before the drone's first packet
        self.ground = GroundMcu(scheduler, self.ground_radio, self.line.mcu,
                                GroundConfig(fmt=fmt, **ground_costs))
        self.drone = DroneMcu(scheduler, self.drone_radio, self.state_source,
                              self.plant.apply_pwm, drone_cfg,
                              self.plant.actuation.motors_off_pwm().tolist(),
                              battery_sense=None if params.power is None else
                              self._battery_now_v, counter_memory=counter_memory)

    def _battery_now_v(self) -> float:
        """The pack's voltage now, V: the drone's loop reads it at events that do not advance
        the plant by themselves, so it brings the plant up to now first."""
        self.scheduler.sync_worlds()
        return self.plant.battery_v

    @property
    def esc_pwm_us(self) -> tuple[int, ...] | None:
        """The pulses the drone's ESCs are getting (None before its first output)."""
        return self.drone.esc_pwm_us

    @property
    def host(self):
        """The laptop's end of the USB serial line (a ByteTransport with an ``arrival`` signal)."""
        return self.line.host

    def stats(self) -> dict:
        """Link and firmware counters for the run's JSON (times in simulated seconds)."""
        d, g = self.drone_radio.stats, self.ground_radio.stats
        out = {
            "radio": {
                "sent": d.sent, "acked": d.acked, "lost": d.lost, "retransmits": d.retransmits,
                "crc_errors": g.crc_errors + d.crc_errors, "duplicates": g.duplicates,
                "rx_fifo_overflows": g.rx_fifo_overflows, "received": g.received,
                "ack_payloads_sent": g.ack_payloads_sent,
            },
            "serial": self.line.stats(),
            "ground_mcu": self.ground.stats(),
            "drone": self.drone.stats(),
        }
        if self.estimator != "truth":
            out["estimator"] = self.state_source.stats()
        return out

