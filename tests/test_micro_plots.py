"""Force-chain picture and force distribution plot (Agg)."""

import matplotlib
import numpy as np

import micro
from micro.plots import force_chains, force_distribution_plot


def test_force_chain_styles():
    net = micro.triangular_lattice(15, 10, K1=1.0, K2=1.0)
    sol = micro.solve(net, force=1.0, angle=60.0)
    fig, ax, lines = force_chains(sol, width_scale=10.0)
    f = sol.bond_forces
    mean = np.abs(f[f != 0]).mean()   # mean of the forces drawn (zero: bonds between held particles)
    strong_c = lines["strong compressive"]
    n_strong = np.sum((f < 0) & (np.abs(f) > mean))
    assert len(strong_c.get_segments()) == n_strong > 0
    widths = np.asarray(strong_c.get_linewidths())
    assert np.allclose(widths, 10.0 * np.abs(f[(f < 0) & (np.abs(f) > mean)]))   # width ~ |force|
    grey = matplotlib.colors.to_rgba("0.55")
    assert np.allclose(strong_c.get_colors()[0], grey)
    assert np.allclose(lines["strong tensile"].get_colors()[0] if len(lines["strong tensile"].get_segments())
                       else matplotlib.colors.to_rgba("black"), matplotlib.colors.to_rgba("black"))
    weak = lines["weak compressive"]
    assert len(weak.get_segments()) == np.sum((f < 0) & (np.abs(f) <= mean) & (f != 0))
    assert weak.get_linestyle()[0][1] is not None          # dotted (a dash pattern)
    assert np.allclose(weak.get_linewidths(), 0.5)
    assert np.sum(f > 0) > 0 and len(lines["weak tensile"].get_segments()) + \
        len(lines["strong tensile"].get_segments()) == np.sum(f > 0)
    assert type(fig.canvas).__name__ in ("FigureCanvasAgg", "FigureCanvasBase")


def test_distribution_plot_uses_the_fit(tmp_path):
    rng = np.random.default_rng(2)
    f = -rng.exponential(0.5, size=50_000)
    fig, ax, dist = force_distribution_plot(f, tail_from=1.0)
    assert abs(dist.slope + 1.0) < 0.05
    fig.savefig(tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 1000
