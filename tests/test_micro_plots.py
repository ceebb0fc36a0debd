"""Force-chain picture and force distribution plot (Agg): the paper's colours, widths
proportional to the force, the legend and its force scale, open bonds, tangential forces
and disks."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.colors import to_rgba

import micro
from micro.plots import draw_forces, force_chains, force_distribution_plot, reference_forces

GREY = to_rgba("0.55")
BLACK = to_rgba("black")


@pytest.fixture(scope="module")
def oblique():
    # an oblique push: the bonds behind the load are stretched, so both signs are present
    net = micro.triangular_lattice(15, 10, K1=1.0, K2=1.0)
    return micro.solve(net, force=1.0, angle=60.0)


def _colours(lc):
    return np.asarray(lc.get_colors())


def test_compression_grey_tension_black_width_proportional(oblique):
    f = oblique.bond_forces
    assert np.sum(f > 0) > 10 and np.sum(f < 0) > 10 and f.max() > 0.1 * np.abs(f).max()
    fig, ax, lines = force_chains(oblique, width_scale=10.0)
    comp, tens = lines["compressive"], lines["tensile"]
    assert len(comp.get_segments()) == np.sum(f < 0) and len(tens.get_segments()) == np.sum(f > 0)
    # every segment of each sign in its colour; the two colours differ
    assert np.allclose(_colours(comp), GREY) and np.allclose(_colours(tens), BLACK)
    assert not np.allclose(GREY, BLACK)
    # the segments are the bonds of that sign, widths 10 x |f|
    seg = oblique.network.positions[oblique.network.bonds]
    assert np.allclose(np.asarray(tens.get_segments()), seg[f > 0])
    assert np.allclose(tens.get_linewidths(), 10.0 * f[f > 0])
    assert np.allclose(comp.get_linewidths(), 10.0 * np.abs(f[f < 0]))
    assert ax.get_xlabel() == "x / d" and ax.get_ylabel() == "z / d"
    assert type(fig.canvas).__name__ in ("FigureCanvasAgg", "FigureCanvasBase")


def test_legend_names_colours_and_gives_the_force_scale(oblique):
    fig, ax, lines = force_chains(oblique, max_width=5.0)
    leg = ax.get_legend()
    texts = [t.get_text() for t in leg.get_texts()]
    handles = dict(zip(texts, leg.legend_handles))
    assert np.allclose(to_rgba(handles["compression"].get_color()), GREY)
    assert np.allclose(to_rgba(handles["tension"].get_color()), BLACK)
    # the force scale: reference lines drawn at the same width per unit force as the bonds
    fmax = np.abs(oblique.bond_forces).max()
    assert lines["width_scale"] == pytest.approx(5.0 / fmax)
    refs = reference_forces(fmax)
    assert len(refs) >= 1 and refs.max() <= fmax
    for v in refs:
        h = handles[f"|f| = {v:g} F"]
        assert h.get_linewidth() == pytest.approx(lines["width_scale"] * v)
    assert "open bond (no force)" not in texts           # no open bond in a harmonic solve


def test_reference_forces_are_round():
    for fmax in (0.6096, 3.7, 148.0, 1e-3 * 2.2):
        v = reference_forces(fmax)
        assert 1 <= len(v) <= 3 and np.all(v <= fmax) and np.all(v > 0)
        mant = v / 10.0 ** np.floor(np.log10(v))
        assert np.all(np.isclose(mant[:, None], [1, 2, 2.5, 3, 4, 5, 6, 7.5, 8]).any(axis=1)), v
    assert reference_forces(0.0).size == 0


def test_one_sided_open_bonds_marked():
    net = micro.triangular_lattice(21, 10)
    sol = micro.solve(net, force=150.0, gravity=1.0, one_sided=True)
    assert sol.open_bonds.sum() > 0
    fig, ax, lines = force_chains(sol, force_unit="mg")
    seg = net.positions[net.bonds]
    assert np.allclose(np.asarray(lines["open"].get_segments()), seg[sol.open_bonds])
    assert lines["open"].get_linestyle()[0][1] is not None          # dotted
    assert len(lines["compressive"].get_segments()) == np.sum(sol.bond_forces < 0)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "open bond (no force)" in texts and any(t.endswith(" mg") for t in texts)


def test_split_at_mean_is_the_papers_diluted_style(oblique):
    f = oblique.bond_forces
    mean = np.abs(f[f != 0]).mean()
    fig, ax, lines = force_chains(oblique, width_scale=10.0, split_at_mean=True)
    strong = (f < 0) & (np.abs(f) > mean)
    assert lines["strong compressive"] is lines["compressive"]
    assert len(lines["compressive"].get_segments()) == strong.sum() > 0
    weak = lines["weak compressive"]
    assert len(weak.get_segments()) == np.sum((f < 0) & (np.abs(f) <= mean))
    assert weak.get_linestyle()[0][1] is not None and np.allclose(weak.get_linewidths(), 0.5)
    assert np.allclose(_colours(weak), GREY) and np.allclose(_colours(lines["weak tensile"]), BLACK)


def test_tangential_forces_and_disks_of_a_packing(oblique):
    # a hand-made frictional solution: tangential forces on a few bonds, radii that differ
    net = oblique.network
    rng = np.random.default_rng(0)
    radius = 0.5 + 0.05 * rng.uniform(-1, 1, net.positions.shape[0])
    pnet = dataclasses.replace(net, radius=radius)
    ft = np.zeros(len(net.bonds))
    ft[::7] = 0.02 * (1 + np.arange(len(ft[::7])) % 3)
    sol = SimpleNamespace(network=pnet, bond_forces=oblique.bond_forces, tangential_forces=ft)
    fig, ax, lines = force_chains(sol, width_scale=20.0)
    bars = np.asarray(lines["tangential"].get_segments())
    assert len(bars) == np.count_nonzero(ft)
    assert np.allclose(lines["tangential"].get_linewidths(), 20.0 * ft[ft != 0])
    i, j = net.bonds[ft != 0].T
    d = net.positions[j] - net.positions[i]
    n = d / np.linalg.norm(d, axis=1)[:, None]
    contact = net.positions[i] + radius[i][:, None] * n
    assert np.allclose(bars.mean(axis=1), contact)                       # centred on the contact
    assert np.allclose(np.einsum("ij,ij->i", bars[:, 1] - bars[:, 0], n), 0.0, atol=1e-12)  # across the bond
    disks = lines["disks"]
    assert np.allclose(disks.get_offsets(), net.positions)
    assert "tangential force" in [t.get_text() for t in ax.get_legend().get_texts()]
    # equal radii: no outlines
    assert "disks" not in force_chains(oblique)[2]


def test_bad_input_names_the_parameter(oblique):
    from core.figures import new_figure

    ax = new_figure().add_subplot()
    seg = oblique.network.positions[oblique.network.bonds]
    with pytest.raises(ValueError, match="forces"):
        draw_forces(ax, seg, oblique.bond_forces[:-1])
    with pytest.raises(ValueError, match="max_width"):
        draw_forces(ax, seg, oblique.bond_forces, max_width=0.0)
    with pytest.raises(ValueError, match="forces"):
        draw_forces(ax, seg, np.full(len(seg), np.nan))


def test_distribution_plot_uses_the_fit(tmp_path):
    rng = np.random.default_rng(2)
    f = -rng.exponential(0.5, size=50_000)
    fig, ax, dist = force_distribution_plot(f, tail_from=1.0)
    assert abs(dist.slope + 1.0) < 0.05
    assert ax.get_legend() is not None and "dimensionless" in ax.get_xlabel()
    fig.savefig(tmp_path / "p.png")
    assert (tmp_path / "p.png").stat().st_size > 1000
