"""The benchmarks' results files (benchmarks/_results.py): runs are kept, never clobbered."""

import importlib.util
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location("_results", Path(__file__).parents[1] / "benchmarks" / "_results.py")
results = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(results)


def _run(path, text, argv=("--cases", "x")):
    with results.record("bench", list(argv), path=str(path)):
        print(text)


def test_a_subset_run_is_added_below_the_earlier_runs_and_the_oldest_dropped(tmp_path, monkeypatch):
    path = tmp_path / "bench.txt"
    monkeypatch.setattr(results, "KEEP_RUNS", 3)
    for k in range(4):
        _run(path, f"table {k}")
    text = path.read_text()
    runs = results._runs(str(path))
    assert len(runs) == 3 and text.count(results.RUN_MARK) == 3
    assert "table 0" not in text and [f"table {k}" in r for k, r in zip((1, 2, 3), runs)] == [True] * 3
    assert text.index("table 1") < text.index("table 2") < text.index("table 3")  # newest last


def test_only_runs_of_the_same_command_line_are_dropped(tmp_path, monkeypatch):
    """A file holds the runs of several command lines (the cases a README cites): many runs of
    one of them drop its own oldest, never the other command's run."""
    path = tmp_path / "bench.txt"
    monkeypatch.setattr(results, "KEEP_RUNS", 2)
    _run(path, "OTHER_CASE", argv=("--cases", "y"))
    for k in range(4):
        _run(path, f"table {k}")
    runs = results._runs(str(path))
    assert len(runs) == 3 and "OTHER_CASE" in runs[0] and "--cases y" in runs[0]
    assert "table 2" in runs[1] and "table 3" in runs[2] and "table 1" not in path.read_text()


def test_a_failed_run_leaves_the_file_and_a_note_stays_with_its_run(tmp_path, monkeypatch):
    path = tmp_path / "bench.txt"
    monkeypatch.setattr(results, "KEEP_RUNS", 2)
    _run(path, "TABLE_ONE")
    with open(path, "a") as f:
        f.write("\n# ---- the big case, run by hand\n")  # a note for the next run, as added by hand
    _run(path, "TABLE_TWO")
    before = path.read_text()
    with pytest.raises(RuntimeError):
        with results.record("bench", [], path=str(path)):
            print("TABLE_HALF")
            raise RuntimeError("stopped")
    assert path.read_text() == before
    _run(path, "TABLE_THREE")  # keeps one earlier run: the second, with the note above it
    text = path.read_text()
    assert "TABLE_ONE" not in text and "# ---- the big case" in text
    assert text.index("# ---- the big case") < text.index("TABLE_TWO") < text.index("TABLE_THREE")


def test_runs_going_at_once_keep_their_own_rows(tmp_path):
    """Two runs of one benchmark at the same time (its cases split over processes) each
    publish their own rows: they shared one partial file, and the first to finish wrote the
    other's rows into its run (NUL bytes between), the second then found no partial file."""
    path = tmp_path / "bench.txt"
    with results.record("bench", ["--cases", "a"], path=str(path)):
        print("TABLE_A")
        with results.record("bench", ["--cases", "b"], path=str(path)):
            print("TABLE_B")
        print("TABLE_A_END")
    text = path.read_text()
    runs = results._runs(str(path))
    assert "\0" not in text and len(runs) == 2
    assert "--cases b" in runs[0] and "TABLE_B" in runs[0] and "TABLE_A" not in runs[0]
    assert "--cases a" in runs[1] and "TABLE_A" in runs[1] and "TABLE_A_END" in runs[1]
    assert not list(tmp_path.glob("*.partial"))
