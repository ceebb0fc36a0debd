"""The timing benchmarks of the frictional angles refuse a bad option by name, at once and
without writing a run to their results file (``--jobs 0`` and ``--repeat 0`` ran one serial
round without a word, ``--angles ''`` recorded an empty run, ``--rounds 0`` ended in numpy's
empty-array error after building the packing)."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]


@pytest.mark.parametrize("script, args, word", [
    ("friction.py", ["--jobs", "0"], "--jobs"),
    ("friction.py", ["--repeat", "0"], "--repeat"),
    ("friction.py", ["--threads", str(10**6)], "--threads"),
    ("friction.py", ["--angles", ""], "--angles"),
    ("friction.py", ["--angles", "90,abc"], "--angles"),
    ("friction_threads.py", ["--rounds", "0"], "--rounds"),
    ("friction_threads.py", ["--variants", ""], "--variants"),
    ("friction_vs_lammps.py", ["--jobs", "0"], "--jobs"),
])
def test_a_bad_option_is_refused_by_name_and_records_nothing(script, args, word):
    results = ROOT / "benchmarks" / "results" / (Path(script).stem + ".txt")
    before = results.read_bytes() if results.exists() else None
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1")
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), *args], capture_output=True, text=True, check=False,
                         timeout=120, env=env, cwd=ROOT)
    assert run.returncode != 0 and word in run.stderr, (run.returncode, run.stdout[-500:], run.stderr[-500:])
    assert "Traceback" not in run.stderr
    assert (results.read_bytes() if results.exists() else None) == before
