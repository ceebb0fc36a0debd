"""examples/force_chains.py runs and shows what it says."""

import importlib.util
from pathlib import Path

import numpy as np

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "force_chains.py"


def test_force_chains_example(tmp_path):
    spec = importlib.util.spec_from_file_location("force_chains_example", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    out = mod.main(["--out", str(tmp_path), "--columns", "41", "--rows", "20", "--systems", "3"])
    for name in ("harmonic", "one_sided", "disordered", "distribution"):
        assert (tmp_path / f"{name}.png").stat().st_size > 5000
    x, response = out["response"]
    assert abs(x[np.argmax(response)]) >= 3          # double-peaked response
    assert 0.10 < out["dilution"] < 0.14
