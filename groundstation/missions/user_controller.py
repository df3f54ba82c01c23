"""Your own controller in a mission: a Python file with the AE353 race template's interface.

The file defines ``make_controller() -> (controller, name)``; the controller has ``reset()``
and ``run(**kwargs) -> [tau_x, tau_y, tau_z, f_z]``, called once per control period with
``dt`` (s), ``mocap_1`` ... ``mocap_4`` (the markers, each a 3-vector), ``next_gate``,
``dir_gate`` (the next gate's centre and direction; a checkpoint or the target in the other
missions), ``is_last_gate`` and ``pos_others`` (other drones' positions, (0, 3) here).  All of
it is in the course's z-up frame (x forward, y left, z up), as in the course simulator, and so
is the answer: torques about its body axes (x forward, y left, z up) and the thrust along body
up, N*m and N.  The ground station maps both to NED/FRD and sends the wrench as pulses over the
same link a built-in controller uses.

The course's rules hold per call: a ``run`` slower than :data:`CALL_LIMIT_S` (5 ms) is a
violation, :data:`MAX_VIOLATIONS` of them disqualify the trial; an exception or an answer that
is not four finite numbers ends it.  Each trial reports what happened (``controller_report``)
and the batch goes on.  A call that runs past :data:`HARD_CAP_S` is interrupted (where the
trial runs on a process's main thread).

An optional attribute ``position_estimate`` (z-up, m), if the controller keeps one, is compared
with the truth (``rmse_est_m``).
"""

from __future__ import annotations

import importlib.util
import math
import signal
import sys
import threading
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from protocol.errors import ConfigError
from protocol.mixer import actuation_for
from protocol.pwm import PwmCommand

#: The AE353 course's limits on ``run``: per call, and how many slow calls disqualify.
CALL_LIMIT_S = 5e-3
MAX_VIOLATIONS = 10
#: A single call is stopped after this long (where signals can interrupt it).
HARD_CAP_S = 0.25
#: z-up (course) <-> NED / FRD: diag(1, -1, -1) both ways.
_FLIP = np.array([1.0, -1.0, -1.0])


class _CallTimeout(Exception):
    pass


@dataclass(frozen=True)
class LoadedController:
    """A controller file that imported and built: its path and the name it gave."""

    path: str
    name: str


@lru_cache(maxsize=8)
def _module(path: str, mtime_ns: int):
    name = f"quadstack_user_controller_{abs(hash((path, mtime_ns)))}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ConfigError("not a Python file", source=path, key="--controller-module")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise ConfigError(f"does not import ({_one_line(exc)})", source=path,
                          key="--controller-module") from None
    if not callable(getattr(module, "make_controller", None)):
        raise ConfigError("has no make_controller()", source=path, key="--controller-module")
    return module


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{exc.__class__.__name__}: {text[0]}" if text else exc.__class__.__name__


def make_user_controller(path: str):
    """A fresh ``(controller, name)`` from the file (its module is imported once per
    process)."""
    p = Path(path)
    try:
        mtime = p.stat().st_mtime_ns
    except OSError as exc:
        raise ConfigError(f"cannot read ({exc.strerror})", source=path,
                          key="--controller-module") from None
    module = _module(str(p.resolve()), mtime)
    try:
        made = module.make_controller()
        controller, name = made
    except Exception as exc:
        raise ConfigError(f"make_controller() failed ({_one_line(exc)})", source=path,
                          key="--controller-module") from None
    for method in ("reset", "run"):
        if not callable(getattr(controller, method, None)):
            raise ConfigError(f"the controller has no {method}()", source=path,
                              key="--controller-module")
    return controller, str(name)


def load_user_controller(path: str) -> LoadedController:
    """Check that the file imports and builds a controller (raises ConfigError in one line
    otherwise)."""
    _, name = make_user_controller(path)
    return LoadedController(str(path), name)


class UserControllerAutopilot:
    """Answers each state with the user controller's wrench (see the module docstring).

    Parameters
    ----------
    loaded : LoadedController
    params : VehicleParams
    pilot : Pilot
        The mission's pilot (kept for the session; the controller decides alone).
    mission : Mission
        Asked for ``target()`` every call.
    inbox : deque
        The marker measurements.
    """

    def __init__(self, loaded: LoadedController, params, pilot, mission, inbox):
        self.pilot = pilot
        self.mission = mission
        self.inbox = inbox
        self.last_state: np.ndarray | None = None
        self.last_sample = None
        self.failed: str | None = None
        self.calls = self.violations = 0
        self.max_call_s = 0.0
        self._dt_s = 1.0 / params.rates.control_hz
        self._actuation = actuation_for(params)
        self._off = tuple(int(v) for v in self._actuation.motors_off_pwm())
        self._markers = None
        self._others = np.zeros((0, 3))
        self.controller, self.name = make_user_controller(loaded.path)
        self._guarded(self.controller.reset)

    def answer(self, sample, now_us: int) -> PwmCommand:
        self.last_sample = sample
        while self.inbox:
            self._markers = self.inbox.popleft()
        command = "arm" if sample.armed is False else "none"
        if self.failed is not None or self._markers is None:
            return PwmCommand(sample.seq, self._off, command)
        out = self._guarded(self.controller.run, **self._inputs())
        if self.failed is not None:
            return PwmCommand(sample.seq, self._off, command)
        wrench = self._wrench(out)
        if wrench is None:
            return PwmCommand(sample.seq, self._off, command)
        pwm, _, _ = self._actuation.realise(wrench)
        self._note_estimate()
        return PwmCommand(sample.seq, pwm, command)

    def _inputs(self) -> dict:
        kwargs = {"dt": self._dt_s}
        for i, m in enumerate(self._markers.markers_ned_m):
            kwargs[f"mocap_{i + 1}"] = np.array(m) * _FLIP
        pos, direction, last = self.mission.target()
        kwargs.update(next_gate=np.asarray(pos) * _FLIP, dir_gate=np.asarray(direction) * _FLIP,
                      is_last_gate=bool(last), pos_others=self._others)
        return kwargs

    def _guarded(self, fn, **kwargs):
        self.calls += 1
        cap = threading.current_thread() is threading.main_thread()
        if cap:
            previous = signal.signal(signal.SIGALRM, _raise_timeout)
            signal.setitimer(signal.ITIMER_REAL, HARD_CAP_S)
        t0 = time.perf_counter()
        try:
            return fn(**kwargs)
        except _CallTimeout:
            self.failed = f"too slow (a call ran past {HARD_CAP_S:g} s)"
        except Exception as exc:
            self.failed = f"raised {_one_line(exc)}"
        finally:
            elapsed = time.perf_counter() - t0
            if cap:
                signal.setitimer(signal.ITIMER_REAL, 0.0)
                signal.signal(signal.SIGALRM, previous)
            self.max_call_s = max(self.max_call_s, elapsed)
            if elapsed > CALL_LIMIT_S:
                self.violations += 1
                if self.violations >= MAX_VIOLATIONS and self.failed is None:
                    self.failed = (f"too slow ({MAX_VIOLATIONS} calls over "
                                   f"{CALL_LIMIT_S * 1e3:g} ms)")
        return None

    def _wrench(self, out) -> np.ndarray | None:
        try:
            values = [float(v) for v in out]
        except (TypeError, ValueError):
            self.failed = f"answered {type(out).__name__}, not four numbers"
            return None
        if len(values) != 4:
            self.failed = f"answered {len(values)} numbers, not four"
            return None
        if not all(math.isfinite(v) for v in values):
            self.failed = "answered a non-finite number"
            return None
        tau_x, tau_y, tau_z, f_z = values
        return np.array([f_z, tau_x, -tau_y, -tau_z])

    def _note_estimate(self) -> None:
        est = getattr(self.controller, "position_estimate", None)
        if est is None:
            return
        try:
            pos = np.asarray(est, dtype=float).reshape(3) * _FLIP
        except (TypeError, ValueError):
            return
        x = np.full(12, np.nan)
        x[9:12] = pos
        self.last_state = x

    def report(self) -> dict:
        """What happened to the controller in this trial (its timing under ``timing``)."""
        return {"name": self.name, "calls": self.calls, "failed": self.failed,
                "timing": {"violations": self.violations,
                           "max_call_ms": self.max_call_s * 1e3}}


def _raise_timeout(signum, frame):
    raise _CallTimeout


def install_user_controller(flight, params, loaded: LoadedController, mission, inbox
                            ) -> UserControllerAutopilot:
    """Put the user controller in the flight's session in place of its autopilot."""
    autopilot = UserControllerAutopilot(loaded, params, flight.session.autopilot.pilot, mission,
                                        inbox)
    flight.session.autopilot = autopilot
    return autopilot
