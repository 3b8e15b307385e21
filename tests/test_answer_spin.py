"""Lock-step answer polling: the block-by-block choice on a simulated clock, the polling receive on a real
bus, and a lock-step run that polls giving the same record as the in-process loop."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import can
import pytest

from plant.answer_spin import AnswerSpin, AnswerSpinConfig, receive_polling
from tests.node_pair import STEPS, lockstep_difference
from tests.onnx_factory import wheel_speed_model


def _drive(spin: AnswerSpin, steps: int, step_ms) -> str:
    """Run ``steps`` steps whose wall time is ``step_ms(k, polling)``; the mode of each block, P or s."""
    t, modes = 0.0, []
    for k in range(steps):
        spin.step(t)
        if k % spin.cfg.block_steps == 0:
            modes.append("P" if spin.polling else "s")
        t += step_ms(k, spin.polling) / 1000
    return "".join(modes)


def test_polls_in_most_blocks_when_polling_is_faster_and_explores_ever_less_often() -> None:
    spin = AnswerSpin()
    modes = _drive(spin, 6000, lambda k, polling: 1.0 if polling else 1.4)
    assert modes[:2] == "Ps"  # both modes measured first
    # explorations after 4, 8, 16 and 32 blocks of the faster mode: 4 sleeping blocks of 60 in all
    assert modes == "Ps" + "PPPP" + "s" + "P" * 8 + "s" + "P" * 16 + "s" + "P" * 27
    assert spin.summary() == {"answer_poll_blocks": 55, "answer_sleep_blocks": 4,
                              "answer_poll_step_us": 1000.0, "answer_sleep_step_us": 1400.0}


def test_sleeps_in_most_blocks_when_polling_is_slower() -> None:
    spin = AnswerSpin()
    modes = _drive(spin, 6000, lambda k, polling: 1.8 if polling else 1.4)
    assert modes.count("P") == 4 and modes.endswith("s" * 20)
    assert spin.spin_s == 0.0


def test_a_change_of_the_machine_is_followed() -> None:
    """Polling pays for 30 s of steps, then costs (another program took a core): the plant stops polling."""
    spin = AnswerSpin()
    modes = _drive(spin, 20000, lambda k, polling: (1.0 if polling else 1.4) if k < 3000 else
                   (1.9 if polling else 1.4))
    assert modes[:30].count("P") >= 25
    assert modes[-60:].count("s") >= 55  # after the change: sleeping, with the rare exploration


def test_zero_poll_never_polls_and_reports_nothing() -> None:
    spin = AnswerSpin(AnswerSpinConfig(spin_s=0.0))
    assert _drive(spin, 1000, lambda k, polling: 1.0) == "s" * 10
    assert spin.summary() == {}


@pytest.mark.parametrize("cfg", [dict(spin_s=-0.001), dict(block_steps=0), dict(explore_every=1),
                                 dict(explore_every=8, explore_max=4)])
def test_a_bad_configuration_is_refused(cfg: dict) -> None:
    with pytest.raises(ValueError, match="spin_s must be"):
        AnswerSpin(AnswerSpinConfig(**cfg))


def test_receive_polling_returns_a_frame_that_arrives_while_it_polls_and_waits_after() -> None:
    a, b = can.Bus(interface="virtual", channel="poll"), can.Bus(interface="virtual", channel="poll")
    try:
        a.send(can.Message(arbitration_id=1, data=b"x", is_extended_id=False))
        assert receive_polling(b, 1.0, time.perf_counter() + 0.5).arbitration_id == 1  # there already
        threading.Timer(0.02, lambda: a.send(can.Message(arbitration_id=2, is_extended_id=False))).start()
        msg = receive_polling(b, 1.0, time.perf_counter() + 0.2)  # arrives during the poll
        assert msg is not None and msg.arbitration_id == 2
        threading.Timer(0.05, lambda: a.send(can.Message(arbitration_id=3, is_extended_id=False))).start()
        msg = receive_polling(b, 1.0, time.perf_counter() + 0.01)  # arrives after the poll: waited for
        assert msg is not None and msg.arbitration_id == 3
        t0 = time.perf_counter()
        assert receive_polling(b, 0.05, time.perf_counter() + 0.01) is None  # nothing: poll, then the timeout
        assert time.perf_counter() - t0 >= 0.05
    finally:
        a.shutdown()
        b.shutdown()


def test_a_lockstep_run_that_polls_equals_the_in_process_loop(tmp_path: Path) -> None:
    """Both modes used (blocks of 10 steps): only how the plant waits changes, not one number of the record."""
    spin = AnswerSpin(AnswerSpinConfig(block_steps=10, explore_every=2, explore_max=2))
    a, b = can.Bus(interface="virtual", channel="poll-lockstep"), can.Bus(interface="virtual", channel="poll-lockstep")
    try:
        assert lockstep_difference(a, b, wheel_speed_model(tmp_path / "vs.onnx"), answer_spin=spin) <= 1e-9
    finally:
        a.shutdown()
        b.shutdown()
    assert spin.blocks[True] >= 1 and spin.blocks[False] >= 1
    assert isinstance(spin.summary()["answer_poll_blocks"], int)
    assert sum(spin.blocks.values()) == (STEPS - 1) // 10
