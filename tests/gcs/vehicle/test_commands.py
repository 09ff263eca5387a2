import pytest

from gcs.vehicle.commands import (
    CommandPolicy,
    CommandRefused,
    CommandStep,
    CommandTimeout,
    PendingCommand,
)


def test_accept_after_in_progress_extends_the_deadline():
    cmd = PendingCommand("f1", 176, (1.0, 6.0), CommandPolicy(tries=2, timeout_s=1.0))
    assert cmd.sent(0.0) == 0
    cmd.on_ack(5, now_s=0.9)  # IN_PROGRESS
    assert cmd.step(1.5) is CommandStep.WAIT
    cmd.on_ack(0, now_s=1.6)
    assert cmd.step(1.6) is CommandStep.ACCEPTED


def test_retry_counts_confirmations_then_times_out():
    cmd = PendingCommand("f1", 22, (), CommandPolicy(tries=2, timeout_s=0.5))
    cmd.sent(0.0)
    assert cmd.step(0.49) is CommandStep.WAIT
    assert cmd.step(0.5) is CommandStep.RESEND
    assert cmd.sent(0.5) == 1
    with pytest.raises(CommandTimeout, match=r"vehicle f1: MAV_CMD_NAV_TAKEOFF \(22\) not acknowledged"):
        cmd.step(1.0)


@pytest.mark.parametrize(("result", "name"), [(1, "TEMPORARILY_REJECTED"), (2, "DENIED"), (4, "FAILED")])
def test_refusals_name_vehicle_command_and_result(result, name):
    cmd = PendingCommand("leader2", 176, (), CommandPolicy())
    cmd.sent(0.0)
    cmd.on_ack(result, 0.1)
    with pytest.raises(CommandRefused) as info:
        cmd.step(0.1)
    assert str(info.value) == f"vehicle leader2: MAV_CMD_DO_SET_MODE (176) refused: MAV_RESULT_{name}"
    assert (info.value.vehicle, info.value.command, info.value.result) == ("leader2", 176, result)
