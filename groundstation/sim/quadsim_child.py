"""The embedded simulated drone as a child process: ``quadsim --vehicle arduino --pty``.

The ``pty:`` link kind (:func:`open_quadsim_pty`, the TUI's default) starts it and flies it exactly
as hardware: through the pty whose path quadsim prints as the first line on stdout. The child runs
in its own session (so a terminal's Ctrl+C or hang-up does not reach it directly) and is always
ended by us: :meth:`VehicleChild.stop` sends SIGTERM to its process group, waits, escalates to
SIGKILL, and reaps it. Every child still running is also stopped at interpreter exit (``atexit``).
Should this process die without any of that (SIGKILL), quadsim ends by itself when the pty's other
end closes.
"""

from __future__ import annotations

import atexit
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

from protocol.errors import ConfigError
from protocol.pwm_key import read_pwm_key
from protocol.wire_format import WireFormat

from ..control.predictor import ack_payload_delay_s
from ..links.datagram import UdpTransport
from ..links.mavlink_open import mavlink_link_on
from ..links.registry import LinkRequest, OpenedLink, SimVehicle
from ..links.serial_open import refuse_pwm_key, serial_link_on

START_TIMEOUT_S = 60.0  # quadsim compiles its plant first when the numba cache is cold
STOP_TIMEOUT_S = 3.0

_live: set[VehicleChild] = set()


def quadsim_argv(sim: SimVehicle, fmt: WireFormat) -> list[str]:
    """The command line of the child: this Python running ``firmware_sim.cli``."""
    argv = [sys.executable, "-m", "firmware_sim.cli", "--vehicle", "arduino", "--pty",
            "--preset", str(sim.preset), "--format", fmt.value, "--seed", str(sim.seed),
            "--loss", sim.loss, "--estimator", sim.estimator, "--data-rate", sim.data_rate,
            "--failsafe-timeout", f"{sim.failsafe_timeout_s:g}",
            "--serial-error-rate", f"{sim.serial_garble:g}"]
    for option, value in (("--setup", sim.setup), ("--rig", sim.rig), ("--spikes", sim.spikes)):
        if value is not None:
            argv += [option, str(value)]
    return argv


def open_quadsim_pty(target: str, request: LinkRequest) -> OpenedLink:
    """Start quadsim on a pty and open a serial link to it, on the wall clock.

    Its stderr (the end-of-run summary) goes to ``FLIGHT.quadsim.log`` beside the flight's
    telemetry log.  The link knows the child's configuration, so latency compensation predicts
    over the child's ACK-payload delay.

    Raises
    ------
    ConfigError
        Options a child cannot take, or the child did not start.
    """
    if target:
        raise ConfigError(f"pty: takes no target, got {target!r}", key="--link")
    sim = request.sim or SimVehicle()
    if sim.state12 is not None or sim.cut_link_at_s is not None or sim.rate_cutoff_hz:
        raise ConfigError("a quadsim child starts on the ground with its defaults: no start "
                          "state, link cut or rate cut-off", key="--link")
    fmt = WireFormat(request.fmt or WireFormat.BINARY)
    argv = quadsim_argv(sim, fmt)
    if request.pwm_key is not None:
        read_pwm_key(request.pwm_key)  # a refused key fails here, before a child starts
        argv += ["--pwm-key", str(request.pwm_key)]
    child = VehicleChild.start(argv,
                               stderr_path=request.sibling_log("quadsim.log"))
    try:
        opened = serial_link_on(child.endpoint, request, label=(
            f"embedded quadsim ({request.params.name}, nRF24 {sim.data_rate}) on "
            f"{child.endpoint}"))
    except BaseException:
        child.stop()
        raise
    opened.predictor_delay_s = ack_payload_delay_s(request.params, fmt, sim.data_rate)
    opened.closers.append(child.stop)
    opened.summary = child.summary
    opened.vehicle_process = child
    return opened


def open_quadsim_pixhawk(target: str, request: LinkRequest) -> OpenedLink:
    """Start ``quadsim --vehicle pixhawk`` sending MAVLink to a UDP port of ours, and fly it.

    The ground station listens on a free loopback port (``udpin:127.0.0.1:P``) and the child
    sends there (``udpout:127.0.0.1:P``), exactly as with a real autopilot's telemetry link.

    Raises
    ------
    ConfigError
        Options a child cannot take, or the child did not start.
    """
    if target:
        raise ConfigError(f"quadsim-pixhawk: takes no target, got {target!r}", key="--link")
    sim = request.sim or SimVehicle()
    if sim.state12 is not None or sim.cut_link_at_s is not None:
        raise ConfigError("a quadsim child starts on the ground: no start state or link cut",
                          key="--link")
    refuse_pwm_key(request, "a MAVLink vehicle signs with --signing-key")
    transport = UdpTransport("udpin:127.0.0.1:0")
    port = transport.port
    argv = [sys.executable, "-m", "firmware_sim.cli", "--vehicle", "pixhawk", "--preset",
            str(sim.preset), "--seed", str(sim.seed), "--estimator",
            "truth" if sim.estimator == "truth" else "kf",
            "--mavlink", f"udpout:127.0.0.1:{port}"]
    if request.signing_key is not None:
        argv += ["--signing-key", str(request.signing_key)]
    try:
        child = VehicleChild.start(argv, stderr_path=request.sibling_log("quadsim.log"))
    except BaseException:
        transport.close()
        raise
    try:
        opened = mavlink_link_on(transport, request,
                                 label=f"embedded quadsim Pixhawk ({request.params.name}) on "
                                       f"udpin:127.0.0.1:{port}")
    except BaseException:
        transport.close()
        child.stop()
        raise
    opened.closers.append(child.stop)
    opened.summary = child.summary
    opened.vehicle_process = child
    return opened


class VehicleChild:
    """A running quadsim child (use :meth:`start`).

    Attributes
    ----------
    endpoint : str
        The pty path to open.
    proc : subprocess.Popen
    stderr_path : Path or None
        Where the child's stderr (its end-of-run summary) goes.
    """

    def __init__(self, proc: subprocess.Popen, endpoint: str, stderr_path: Path | None):
        self.proc = proc
        self.endpoint = endpoint
        self.stderr_path = stderr_path
        self.returncode: int | None = None

    @classmethod
    def start(cls, argv: list[str], *, stderr_path: str | os.PathLike | None = None,
              timeout_s: float = START_TIMEOUT_S) -> VehicleChild:
        """Start ``argv`` and wait for the endpoint line.

        Raises
        ------
        ConfigError
            The child exited or printed nothing within ``timeout_s`` (its stderr is quoted).
        """
        err_path = Path(stderr_path) if stderr_path is not None else None
        if err_path is not None:
            err_path.parent.mkdir(parents=True, exist_ok=True)
            err = open(err_path, "w", encoding="utf-8")
        else:
            err = subprocess.DEVNULL
        try:
            proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                    stderr=err, start_new_session=True)
        except OSError as exc:
            raise ConfigError(f"cannot start the simulated vehicle: {exc.strerror or exc}",
                              source=argv[0]) from None
        finally:
            if err is not subprocess.DEVNULL:
                err.close()  # the child has its own copy
        child = cls(proc, "", err_path)
        _live.add(child)
        try:
            child.endpoint = child._first_line(timeout_s)
        except BaseException:
            child.stop()
            raise
        return child

    def _first_line(self, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        out = self.proc.stdout
        line = b""
        while not line.endswith(b"\n"):
            left = deadline - time.monotonic()
            ready, _, _ = select.select([out], [], [], max(0.0, left))
            if not ready:
                raise ConfigError(f"the simulated vehicle printed no endpoint within "
                                  f"{timeout_s:g} s")
            chunk = os.read(out.fileno(), 1)
            if not chunk:
                code = self.proc.wait()
                raise ConfigError(f"the simulated vehicle exited ({code}): {self._stderr_tail()}")
            line += chunk
        return line.decode("utf-8", "replace").strip()

    def _stderr_tail(self) -> str:
        if self.stderr_path is None or not self.stderr_path.exists():
            return "no message"
        lines = self.stderr_path.read_text(encoding="utf-8", errors="replace").strip()
        return lines.splitlines()[-1] if lines else "no message"

    @property
    def alive(self) -> bool:
        return self.proc.poll() is None

    def stop(self, timeout_s: float = STOP_TIMEOUT_S, grace_s: float = 0.5) -> int | None:
        """End the child and reap it; its exit status.

        First ``grace_s`` for it to end by itself (it does once its pty peer has closed, with
        its summary written), then SIGTERM to its group, then SIGKILL.
        """
        _live.discard(self)
        if self.returncode is not None:
            return self.returncode
        try:
            self.proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            pass
        for sig in (signal.SIGTERM, signal.SIGKILL):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                self.proc.wait(timeout_s)
            except subprocess.TimeoutExpired:
                continue
        self.returncode = self.proc.wait()
        if self.proc.stdout is not None:
            self.proc.stdout.close()
        return self.returncode

    def summary(self) -> str | None:
        """The child's last stderr line (quadsim's end-of-run summary), if any."""
        if self.stderr_path is None or not self.stderr_path.exists():
            return None
        text = self.stderr_path.read_text(encoding="utf-8", errors="replace").strip()
        return text.splitlines()[-1] if text else None


def stop_all() -> None:
    """Stop every child still running (atexit, and the signal paths of the app)."""
    for child in list(_live):
        child.stop()


atexit.register(stop_all)
