"""zencbf bench network's table, breaking point and figure, from given rows (no network)."""

from __future__ import annotations

from tools.bench.network import breaking_point, figure, markdown

ROWS = [
    {
        "kind": "delay",
        "value": 0.0,
        "reached": 4,
        "robots": 4,
        "contacts": 0,
        "success": True,
        "all_reached_at": 9.5,
        "p50_ms": 2.0,
        "p99_ms": 5.0,
    },
    {
        "kind": "delay",
        "value": 300.0,
        "reached": 2,
        "robots": 4,
        "contacts": 0,
        "success": False,
        "all_reached_at": None,
        "p50_ms": 610.0,
        "p99_ms": 700.0,
    },
    {
        "kind": "delay",
        "value": 400.0,
        "reached": 0,
        "robots": 4,
        "contacts": 1,
        "success": False,
        "all_reached_at": None,
        "p50_ms": None,
        "p99_ms": None,
    },
    {
        "kind": "loss",
        "value": 10.0,
        "reached": 4,
        "robots": 4,
        "contacts": 0,
        "success": True,
        "all_reached_at": 10.1,
        "p50_ms": 30.0,
        "p99_ms": 400.0,
    },
]
META = {
    "cpu": "cpu",
    "cores": 2,
    "os": "Linux",
    "python": "3.11",
    "commit": "abc1234",
    "date": "2026-12-15",
}


def test_the_breaking_point_is_the_first_failing_value_of_each_sweep():
    assert breaking_point(ROWS, "delay") == 300.0
    assert breaking_point(ROWS, "loss") is None


def test_the_markdown_says_how_it_was_made_and_lists_every_run():
    text = markdown(ROWS, META, "zencbf bench network")
    assert "`zencbf bench network`" in text and "abc1234" in text and "2 cores" in text
    assert "first fails at 300 ms one-way" in text and "never failed in the sweep" in text
    assert "| 300 ms delay | 2/4 | 0 | - | 610.0 / 700.0 |" in text
    assert text.count("\n| ") == 5  # header and 4 rows


def test_the_figure_is_a_png(tmp_path):
    path = tmp_path / "figures" / "network.png"
    figure(ROWS, path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
