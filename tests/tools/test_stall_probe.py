"""The machine stall probe's summary names each bin by its own edges."""

from tools.stall_probe import EDGES_MS, summary_line


def test_summary_line_pairs_each_count_with_its_bin():
    figures = {"seconds": 600.0, "max_late_ms": 123.4, "hist_edges_ms": list(EDGES_MS),
               "hist": [100, 1, 2, 3, 4, 5, 6, 7], "late_over_10ms": [], "steal_ms": 440.0}
    line = summary_line(figures)
    assert "(ms 5-10:3 10-20:4 20-50:5 50-100:6 >100:7)" in line
    assert "123.4 ms late over 600 s" in line
    assert "host steal 440 ms" in line


def test_summary_line_says_when_steal_is_unknown():
    figures = {"seconds": 1.0, "max_late_ms": 0.1, "hist_edges_ms": list(EDGES_MS),
               "hist": [1000, 0, 0, 0, 0, 0, 0, 0], "late_over_10ms": [], "steal_ms": None}
    assert summary_line(figures).endswith("host steal unknown")
