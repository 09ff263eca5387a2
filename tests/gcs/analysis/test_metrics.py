"""Figures with nothing to measure are NaN ("not measured"), said without a numpy warning."""

from __future__ import annotations

import warnings
from types import SimpleNamespace

import numpy as np

from gcs.analysis.metrics import _rms_of_measured, formation_error


def test_a_tick_with_no_leader_measured_has_no_formation_error_and_no_warning():
    nan = np.nan
    trace = SimpleNamespace(
        leader_pos_m=np.array([[[1.0, nan, 0.0], [nan, nan, nan]], [[nan, nan, nan], [nan, nan, nan]]]),
        l0_pos_m=np.zeros((2, 3)),
    )
    shape = SimpleNamespace(offsets_m=np.zeros((2, 3)), formation_center_m=np.zeros(3))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        err = formation_error(trace, shape)  # type: ignore[arg-type]
    assert err[0] == 1.0 and np.isnan(err[1])


def test_the_rms_is_over_the_samples_there_are_and_nan_with_none():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _rms_of_measured(np.array([[1.0, np.nan], [4.0, np.nan]])) == np.sqrt(2.5)
        assert np.isnan(_rms_of_measured(np.full((3, 2), np.nan)))
