"""An attacker's nRF24 on the link's channel and address answers the drone before the ground MCU
(PROTOCOL.md §3): without authentication it drives the motors; with ``--pwm-key`` every one of
its injected and replayed commands is rejected and counted, and the drone keeps flying on the
real ground station's commands."""

import numpy as np
import pytest

from firmware_sim.radio.attacker import AttackerRadio

from .rig import build, check_radio_counters, fly, write_key

#: Pulses no LQR answer near hover would ever send together: a roll-and-yaw yank.
ATTACK_PWM_US = (1950, 1050, 1950, 1050)
DURATION_S = 8.0
START_S = 2.0


def attacked(*, pwm_key=None, replay_share=0.5, answer_share=0.2, seed=11):
    run = build("hover", duration_s=DURATION_S, seed=seed, pwm_key=pwm_key)
    attacker = AttackerRadio(np.random.default_rng(seed), pwm_us=ATTACK_PWM_US,
                             answer_share=answer_share, replay_share=replay_share,
                             start_us=int(START_S * 1e6)).attach(run.vehicle.air)
    return fly(run, log_escs=True), attacker


def test_without_authentication_the_attacker_drives_the_motors():
    flown, attacker = attacked(replay_share=0.0)
    driven = sum(p == ATTACK_PWM_US for p in flown.esc_log)
    assert attacker.stats.injected > 100
    # every injected command was taken as the ground station's: the ESCs got its pulses
    assert driven == attacker.stats.injected
    assert flown.drone.decoder.rejected == dict.fromkeys(flown.drone.decoder.rejected, 0)
    check_radio_counters(flown.result)
    err = flown.max_err_after(START_S)
    print(f"\nattack without a key: {attacker.stats.as_dict()}, {driven} of the drone's "
          f"outputs were the attacker's pulses; hover error up to {err:.2f} m")
    assert err > 0.2  # it really moved the drone


def test_with_authentication_every_forged_and_replayed_command_is_rejected(tmp_path):
    key = write_key(tmp_path / "pwm.key")
    calm = fly(build("hover", duration_s=DURATION_S, seed=11, pwm_key=key))
    flown, attacker = attacked(pwm_key=key)
    stats, rejected = attacker.stats, flown.drone.decoder.rejected
    assert stats.injected > 50 and stats.replayed > 50 and stats.captured > 500
    assert rejected["tag"] == stats.injected        # forged: the attacker has no key
    assert rejected["replay"] == stats.replayed     # captured: the counter is used up
    assert sum(rejected.values()) == stats.answers  # and nothing of the ground's refused
    assert ATTACK_PWM_US not in flown.esc_log
    result = flown.result
    assert result["drone"]["failsafe_events"] == 0 and result["link"]["failsafe_events"] == 0
    assert result["link"]["pwm_auth"] is True
    check_radio_counters(result)
    # still flying on the real ground station's commands: the hover holds as without attack
    err, calm_err = flown.max_err_after(START_S + 1.0), calm.max_err_after(START_S + 1.0)
    print(f"\nattack with --pwm-key: {stats.as_dict()}, drone rejected {rejected}; "
          f"hover error after the attack began: max {err * 100:.1f} cm "
          f"(no attacker {calm_err * 100:.1f} cm)")
    assert err < 0.10


@pytest.mark.parametrize("share", [0.5])
def test_an_attacker_answering_half_the_packets_still_cannot_command(tmp_path, share):
    key = write_key(tmp_path / "pwm.key")
    flown, attacker = attacked(pwm_key=key, answer_share=share, seed=12)
    assert sum(flown.drone.decoder.rejected.values()) == attacker.stats.answers
    assert ATTACK_PWM_US not in flown.esc_log
    assert flown.result["drone"]["failsafe_events"] == 0
