"""examples/green_function.py runs and shows what it says."""

import importlib.util
import math
from pathlib import Path

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "green_function.py"


def test_green_function_example(tmp_path):
    spec = importlib.util.spec_from_file_location("green_function_example", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    res = mod.main(tmp_path, ratios=(1.0, 1e-2), rtol=1e-3)
    assert (tmp_path / "green_function.png").stat().st_size > 10000
    for r in res.values():
        assert r["error"] < 2e-3 and r["estimate"] < 1e-3
    assert res[1.0]["peak_x"] == 0.0  # single peak under the load
    assert abs(res[1e-2]["peak_x"] - 1 / math.sqrt(3)) < 0.02  # split towards the characteristics
