"""``slab tradeoff SCENE``: error versus wall time over the solvers' accuracy knobs."""

from __future__ import annotations

from . import clitools
from .cmd_run import _safe
from .study import parse_values, write_atomic, write_text_atomic
from .tradeoff import ERRORS, Knobs, measure, plot


def _floats(text):

    return tuple(float(v) for v in parse_values(text, name="tradeoff knob"))


def register(sub):
    p = sub.add_parser(
        "tradeoff", help="measure speed against accuracy: FE mesh, order and rtol, series, network solvers",
        description="Time every accuracy knob of a scene and measure its numerical error against the best "
                    "answer to the same problem: FE mesh resolution x element order and requested tolerance "
                    "rtol, the continuum series (roller walls; reference: the series at 1e-12, else the "
                    "finest FE), and with a harmonic network the direct solve, AMG at several tolerances and "
                    "the exact lattice series (perfect lattices, mirror walls). The coarse-graining width's "
                    "network-continuum difference (physics) is measured and drawn apart. Writes tradeoff.csv, "
                    "tradeoff.nc and a plot (PNG and PDF) with each family's Pareto front and every point "
                    "labelled with its setting.")
    clitools.add_scene(p)
    p.add_argument("--orders", default="2,3", help="element orders (default 2,3)")
    p.add_argument("--resolutions", default="0.5,1,2", help="mesh resolutions at fixed mesh (default 0.5,1,2)")
    p.add_argument("--rtols", default="1e-2,1e-3,1e-4",
                   help="requested FE tolerances, order chosen by the solver (default 1e-2,1e-3,1e-4)")
    p.add_argument("--series-rtols", default="1e-3,1e-6", help="continuum series tolerances (default 1e-3,1e-6)")
    p.add_argument("--amg-rtols", default="1e-8,1e-10,1e-12",
                   help="network AMG tolerances (default 1e-8,1e-10,1e-12)")
    p.add_argument("--widths", default="0.5,1,2", help="coarse-graining widths (default 0.5,1,2)")
    clitools.add_common(p, "slab-out/<scene name>-tradeoff")
    p.set_defaults(func=main)


def main(args) -> int:
    import xarray as xr


    scene = clitools.load_scene(args)
    if "continuum" not in scene.models:
        raise ValueError(f"{scene.source}: scene.models: slab tradeoff measures the continuum solver; "
                         "the scene must include 'continuum'")
    knobs = Knobs(orders=tuple(parse_values(args.orders, name="--orders")), resolutions=_floats(args.resolutions),
                  rtols=_floats(args.rtols), widths=_floats(args.widths), series_rtols=_floats(args.series_rtols),
                  amg_rtols=_floats(args.amg_rtols))
    out = clitools.out_dir(args, f"slab-out/{_safe(scene.name)}-tradeoff")
    df, ref = measure(scene, knobs, progress=not args.quiet)
    write_text_atomic(df.to_csv(index=False), out / "tradeoff.csv")
    ds = xr.Dataset({c: ("config", df[c].to_numpy()) for c in df.columns if c != "knob"},
                    coords={"config": df.index.to_numpy(), "knob": ("config", df["knob"].astype(str).to_numpy())},
                    attrs={"reference": ref, "scene_hash": scene.content_hash(), "scene_json": scene.canonical_json()})
    write_atomic(ds, out / "tradeoff.nc")
    figs = plot(df, out, ref, title=f"{scene.name}: speed / accuracy")
    if not args.quiet:
        import pandas as pd

        with pd.option_context("display.width", 160, "display.precision", 3):
            print(df.drop(columns="warnings").to_string(index=False))
        print(ERRORS)
        print(f"\nreference: {ref}; Pareto front marked; wrote {out}/tradeoff.csv, tradeoff.nc, "
              + ", ".join(p.name for p in figs))
    # a configuration's warnings are part of the measurement (its warnings column): shown,
    # one line each, without turning the exit code
    for i, row in df.iterrows():
        if row["warnings"]:
            for text in row["warnings"].split(" | "):
                clitools.warn(f"slab tradeoff: warning: configuration {i} ({row['knob']}, order {row['order']}): "
                              f"{text}")
    return 0
