"""A MAVSDK-Python 4.x ground station for the integration tests, run as its own process.

    python mavsdk_peer.py PORT TIMEOUT_S

Listens on udpin://127.0.0.1:PORT, finds the autopilot, reads telemetry (position, attitude,
armed), arms, discovers the gimbal with the Gimbal plugin, takes control, points it and reads
its attitude back; prints one JSON object on stdout (what it saw) and exits.  Every step has its
own bound, so a vehicle that does not answer ends it with what it got.
"""

from __future__ import annotations

import asyncio
import json
import sys


async def _first(agen, timeout_s):
    async def get():
        async for item in agen:
            return item
    return await asyncio.wait_for(get(), timeout_s)


async def main(port: int, timeout_s: float) -> dict:
    from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action import ActionAsync
    from mavsdk.asyncio.plugins.gimbal import ControlMode, GimbalAsync, GimbalMode, SendMode
    from mavsdk.asyncio.plugins.telemetry import TelemetryAsync

    out: dict = {"steps": []}
    mav = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        await mav.add_any_connection(f"udpin://127.0.0.1:{port}")
        system = await mav.first_autopilot(timeout_s)
        if system is None:
            out["error"] = "no autopilot"
            return out
        out["steps"].append("autopilot")
        tel, act, gim = TelemetryAsync(system), ActionAsync(system), GimbalAsync(system)
        pos = await _first(tel.subscribe_position(), timeout_s)
        out["position"] = [pos.latitude_deg, pos.longitude_deg, pos.relative_altitude_m]
        att = await _first(tel.subscribe_attitude_euler(), timeout_s)
        out["attitude_deg"] = [att.roll_deg, att.pitch_deg, att.yaw_deg]
        out["steps"].append("telemetry")
        await asyncio.wait_for(act.arm(), timeout_s)
        out["armed"] = await _first(tel.subscribe_armed(), timeout_s)
        out["steps"].append("armed")
        gimbals = await _first(gim.subscribe_gimbal_list(), timeout_s)
        items = list(gimbals.gimbals)
        out["gimbals"] = [{"id": g.gimbal_id, "vendor": g.vendor_name, "model": g.model_name,
                           "manager_component": g.gimbal_manager_component_id}
                          for g in items]
        gimbal_id = items[0].gimbal_id
        await asyncio.wait_for(gim.take_control(gimbal_id, ControlMode.PRIMARY), timeout_s)
        status = await _first(gim.subscribe_control_status(), timeout_s)
        out["control"] = [int(status.control_mode), status.sysid_primary_control,
                          status.compid_primary_control]
        out["steps"].append("control")
        await asyncio.wait_for(gim.set_angles(gimbal_id, 0.0, -30.0, 40.0,
                                              GimbalMode.YAW_FOLLOW, SendMode.ONCE), timeout_s)
        out["steps"].append("pointed")
        await asyncio.sleep(2.5)          # 40° of yaw at 75°/s, 30° of pitch at 25°/s
        attitude = await _first(gim.subscribe_attitude(), timeout_s)
        e = attitude.euler_angle_forward
        out["gimbal_deg"] = [e.roll_deg, e.pitch_deg, e.yaw_deg]
        out["steps"].append("attitude")
        await asyncio.wait_for(act.disarm(), timeout_s)
        out["steps"].append("disarmed")
    except Exception as exc:             # report what was reached, whatever went wrong
        out["error"] = f"{type(exc).__name__}: {exc}"
    finally:
        mav.destroy()
    return out


if __name__ == "__main__":
    result = asyncio.run(main(int(sys.argv[1]), float(sys.argv[2])))
    print(json.dumps(result), flush=True)
