"""gcs.control.reference.HoldableReference: holds with reasons; held while any reason is."""

import numpy as np

from gcs.control.reference import HoldableReference, ReferenceCurve
from gcs.mission import load_mission


def _reference():
    return HoldableReference(ReferenceCurve(load_mission("triangle").reference))


def test_never_held_it_is_the_curve_and_held_it_stands_still_then_goes_on_lagging():
    ref = _reference()
    curve = ref._curve
    assert np.array_equal(ref.at(3.0).pos_m, curve.at(3.0).pos_m)
    ref.hold(2.0)
    assert ref.held and np.array_equal(ref.at(5.0).pos_m, curve.at(2.0).pos_m)
    assert not ref.at(5.0).vel_m_s.any()
    ref.resume(5.0)
    assert np.array_equal(ref.at(6.0).pos_m, curve.at(3.0).pos_m)  # 3 s held: 3 s behind


def test_the_operators_resume_does_not_resume_a_reference_stale_telemetry_holds():
    ref = _reference()
    ref.hold(2.0, "stale telemetry")
    ref.hold(3.0)  # the operator's
    ref.resume(4.0)
    assert ref.held and ref.held_for("stale telemetry") and not ref.held_for("operator")
    ref.resume(6.0, "stale telemetry")
    assert not ref.held
    assert np.array_equal(ref.at(7.0).pos_m, ref._curve.at(3.0).pos_m)  # held from 2 s to 6 s


def test_resuming_what_was_never_held_changes_nothing():
    ref = _reference()
    ref.resume(1.0, "stale telemetry")
    assert not ref.held and np.array_equal(ref.at(4.0).pos_m, ref._curve.at(4.0).pos_m)
