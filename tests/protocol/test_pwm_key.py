"""The PWM key file and the counter file beside it (protocol.pwm_key): a secret refused when
others can read it, a counter that a restarted ground station continues above."""

import os

import pytest

from protocol.errors import ConfigError
from protocol.pwm import PwmCommand, PwmVerifier
from protocol.pwm_key import CounterStore, open_signer, read_pwm_key

KEY_HEX = "a5" * 32
CMD = PwmCommand(1, (1500, 1500, 1500, 1500))


def key_file(tmp_path, text=KEY_HEX + "\n", mode=0o600):
    path = tmp_path / "pwm.key"
    path.write_text(text)
    path.chmod(mode)
    return path


def test_the_key_is_read_from_a_private_file(tmp_path):
    assert read_pwm_key(key_file(tmp_path)) == bytes.fromhex(KEY_HEX)
    assert read_pwm_key(key_file(tmp_path, f"  {KEY_HEX.upper()}\r\n", 0o400)) == \
        bytes.fromhex(KEY_HEX)


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o620, 0o666])
def test_a_key_others_may_read_or_write_is_refused_with_what_to_do(tmp_path, mode):
    path = key_file(tmp_path, mode=mode)
    with pytest.raises(ConfigError, match=f"mode {mode:04o}.*chmod 600") as exc:
        read_pwm_key(path)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize("text", ["", "abcd", "a5" * 31, "a5" * 33, "g5" + "a5" * 31,
                                  "a5" * 16 + " " + "a5" * 16])
def test_anything_but_64_hex_characters_is_refused(tmp_path, text):
    with pytest.raises(ConfigError, match="64 hexadecimal characters"):
        read_pwm_key(key_file(tmp_path, text))


def test_a_missing_key_a_folder_and_a_fifo_are_refused_without_hanging(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        read_pwm_key(tmp_path / "missing.key")
    (tmp_path / "dir").mkdir(mode=0o700)
    with pytest.raises(ConfigError, match="not a regular file"):
        read_pwm_key(tmp_path / "dir")
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo, 0o600)
    with pytest.raises(ConfigError, match="not a regular file"):
        read_pwm_key(fifo)  # opened without blocking: no writer needed to refuse it


def test_a_restarted_signer_goes_on_above_every_counter_used_even_after_a_crash(tmp_path):
    key = key_file(tmp_path)
    drone = PwmVerifier(bytes.fromhex(KEY_HEX))
    first = open_signer(key, block=10)
    for _ in range(25):
        drone.verify(first.sign(CMD))
    # the process dies here: nothing is written on the way out
    second = open_signer(key, block=10)
    payload = second.sign(CMD)
    assert drone.verify(payload) == CMD and drone.replayed == 0
    assert second.last_counter > first.last_counter
    assert (tmp_path / "pwm.key.counter").stat().st_mode & 0o777 == 0o600


def test_the_counter_file_is_written_once_per_block(tmp_path):
    store = CounterStore(tmp_path / "k.counter", block=10)
    from protocol.pwm import PwmSigner

    signer = PwmSigner(bytes(32), last_counter=store.load(), reserve=store.reserve)
    signer.reserve_ahead()
    for _ in range(25):
        signer.sign(CMD)
    assert store.writes == 3 and store.load() == 30  # reserved 1-10, 11-20, 21-30
    assert not (tmp_path / "k.counter.tmp").exists()


@pytest.mark.parametrize("text", ["", "12x", "-5", str(2**32)])
def test_a_counter_file_that_holds_no_counter_refuses_the_key(tmp_path, text):
    (tmp_path / "pwm.key.counter").write_text(text)
    with pytest.raises(ConfigError, match="counter"):
        open_signer(key_file(tmp_path))


def test_a_counter_that_cannot_be_written_fails_at_start_not_in_flight(tmp_path):
    from protocol.pwm import PwmSigner

    (tmp_path / "file").write_text("")
    store = CounterStore(tmp_path / "file" / "k.counter")  # its folder is a file
    signer = PwmSigner(bytes(32), reserve=store.reserve)
    with pytest.raises(ConfigError, match="cannot write the PWM counter"):
        signer.reserve_ahead()
