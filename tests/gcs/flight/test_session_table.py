"""The summary table `gcs fly` prints: every link counter of every vehicle."""

from rich.console import Console

from gcs.flight.session import summary_table as _table


def test_the_table_shows_each_vehicles_link_and_telemetry_counts():
    counts = {"sent": 12, "received": 34, "lost": 1, "reordered": 2, "duplicated": 3, "stale": 4}
    summary = {
        "real_time_factor": 2.0, "saturated_follower_ticks": 0, "phases": {"l0": "done"},
        "messages": {"l0": counts},
    }  # fmt: skip
    console = Console(width=200, record=True)
    console.print(_table("triangle", {"finite-time": summary}))
    row = next(line for line in console.export_text().splitlines() if "l0:" in line)
    assert "sent / received / lost / reordered / duplicated / stale" in row
    assert "12 / 34 / 1 / 2 / 3 / 4" in row


def test_the_table_says_how_long_stale_telemetry_braked_whom():
    base = {"real_time_factor": 2.0, "saturated_follower_ticks": 0, "phases": {}, "messages": {}}
    spells = {"l0": {"periods": 50, "spells": 1, "longest_s": 1.0, "oldest_age_s": 1.5},
              "f1": {"periods": 7, "spells": 2, "longest_s": 0.08, "oldest_age_s": 0.6}}  # fmt: skip
    cells = {}
    for key, value in (("braked", spells), ("none", {}), ("off", None)):
        console = Console(width=200, record=True)
        console.print(_table("triangle", {"finite-time": {**base, "stale_telemetry": value}}))
        cells[key] = next(line for line in console.export_text().splitlines() if "stale telemetry" in line)
    assert "57 (2 aircraft; l0: 1.00 s)" in cells["braked"]
    assert cells["none"].rstrip(" │").endswith("0") and cells["off"].rstrip(" │").endswith("off")


def test_the_table_counts_the_transit_guards_periods():
    base = {"real_time_factor": 2.0, "saturated_follower_ticks": 0, "phases": {}, "messages": {}}
    changed = {"periods": {"f3": 164, "l2": 40}, "infeasible": {}, "max_change_m_s": 0.4}
    unchanged = {"periods": {}, "infeasible": {}, "max_change_m_s": 0.0}
    cells = {}
    for key, value in (("changed", changed), ("none", unchanged), ("off", None)):
        console = Console(width=200, record=True)
        console.print(_table("triangle", {"finite-time": {**base, "transit_guard": value}}))
        cells[key] = next(line for line in console.export_text().splitlines() if "transit guard" in line)
    assert "204 (2 aircraft; f3: 164)" in cells["changed"]
    assert cells["none"].rstrip(" │").endswith("0") and cells["off"].rstrip(" │").endswith("off")
