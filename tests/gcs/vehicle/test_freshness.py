"""The newest sample of each type wins; a large step back after a silence is a reboot."""

from gcs.vehicle.freshness import REBOOT_SILENCE_S, REBOOT_STEP_BACK_S, SampleFreshness, Verdict

LPN, ATT = "LOCAL_POSITION_NED", "ATTITUDE_QUATERNION"


def test_newer_is_applied_older_and_equal_are_stale_and_counted():
    f = SampleFreshness()
    assert f.judge(LPN, 10.00, 0.0) is Verdict.NEW
    assert f.judge(LPN, 10.02, 0.0) is Verdict.NEW
    assert f.judge(LPN, 10.01, 0.0) is Verdict.STALE  # late
    assert f.judge(LPN, 10.02, 0.0) is Verdict.STALE  # a repeat
    assert f.judge(LPN, 10.03, 0.0) is Verdict.NEW
    assert (f.stale, f.reboots) == (2, 0)


def test_each_type_has_its_own_newest():
    f = SampleFreshness()
    assert f.judge(LPN, 10.0, 0.0) is Verdict.NEW
    assert f.judge(ATT, 5.0, 0.0) is Verdict.NEW  # older than the position: another stream
    assert f.judge(ATT, 4.0, 0.0) is Verdict.STALE


def test_a_large_step_back_after_a_silence_is_a_reboot():
    f = SampleFreshness()
    f.judge(LPN, 60.0, 100.0)
    back = 60.0 - REBOOT_STEP_BACK_S - 0.5
    assert f.judge(LPN, back, 100.0 + REBOOT_SILENCE_S) is Verdict.REBOOT
    assert f.judge(LPN, back + 0.02, 100.0 + REBOOT_SILENCE_S) is Verdict.NEW  # the new boot's
    assert f.judge(LPN, back + 0.01, 100.0 + REBOOT_SILENCE_S) is Verdict.STALE
    assert (f.stale, f.reboots) == (1, 1)


def test_a_large_step_back_amid_a_flowing_stream_is_stale_until_the_silence_is_long_enough():
    """E.g. a second autopilot with the same sysid: the vehicle is not flipped between the two;
    and a missed reboot costs at most REBOOT_SILENCE_S of samples."""
    f = SampleFreshness()
    f.judge(LPN, 60.0, 100.0)
    assert f.judge(LPN, 1.0, 100.0 + REBOOT_SILENCE_S / 2) is Verdict.STALE
    assert f.judge(LPN, 1.1, 100.0 + REBOOT_SILENCE_S) is Verdict.REBOOT  # nothing applied since


def test_a_small_step_back_after_a_silence_is_stale():
    """A late frame after an outage is not a reboot."""
    f = SampleFreshness()
    f.judge(LPN, 60.0, 100.0)
    assert f.judge(LPN, 60.0 - REBOOT_STEP_BACK_S, 100.0 + 10 * REBOOT_SILENCE_S) is Verdict.STALE
