"""The summary file is JSON any parser reads: what could not be measured is null."""

import json
import math

import pytest

from gcs.flight.summary_file import finite_or_none, write_summary


def _strict(text):
    def refuse(token):
        raise ValueError(f"not JSON: {token}")

    return json.loads(text, parse_constant=refuse)


def test_a_figure_not_measured_is_written_as_null_and_the_file_is_strict_json(tmp_path):
    summary = {
        "steady_formation_error_m": 0.1, "follower_velocity_error_m_s": math.nan,
        "settle_time_s": {"0.1": None, "0.05": math.inf}, "pair": ("l1", -math.inf), "n": 3,
    }  # fmt: skip
    path = tmp_path / "deep" / "summary.json"
    write_summary(path, summary)
    assert _strict(path.read_text()) == {
        "steady_formation_error_m": 0.1, "follower_velocity_error_m_s": None,
        "settle_time_s": {"0.1": None, "0.05": None}, "pair": ["l1", None], "n": 3,
    }  # fmt: skip
    with pytest.raises(ValueError, match="not JSON: NaN"):
        _strict(json.dumps({"x": math.nan}))  # what it used to write


def test_finite_values_pass_unchanged():
    assert finite_or_none({"a": [1.5, 2], "b": "x", "c": True}) == {"a": [1.5, 2], "b": "x", "c": True}
