"""``plant roads list | export | plot``: the road families and their parameters, OpenCRG export, plots."""

from __future__ import annotations

import argparse

from plant.errors import PlantError
from plant.roads import family as families
from plant.roads.family import LAYOUT_FIELDS
from plant.roads.registry import ROAD_NAMES, make_road

ROAD_HELP = ("road: a family with optional parameters (FAMILY[:KEY=VALUE,...], e.g. cleats, iso8608-C:seed=3, "
             "waves:wavelength_m=12; 'plant roads list' shows them all) or a path to an OpenCRG .crg file")


def _show(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _cmd_list(args: argparse.Namespace) -> int:
    for name in ROAD_NAMES:
        fam = families.get(name)
        print(f"{name:14s} {fam.summary}")
        if args.brief:
            continue
        own = {k: v for k, v in fam.parameters().items() if k not in LAYOUT_FIELDS}
        if own:
            print(" " * 15 + ", ".join(f"{k}={_show(v)}" for k, v in own.items()))
    layout = families.get("cleats").parameters()
    print("every family also takes the grid's " + ", ".join(f"{k}={_show(layout[k])}" for k in LAYOUT_FIELDS)
          + "\nrandom families (those with seed=) also take --seed; any other path is read as OpenCRG")
    return 0


def _cmd_export(args: argparse.Namespace) -> int:
    from plant.roads.crg import write_crg
    road = make_road(args.road, length_m=args.length, seed=args.seed)
    write_crg(road, args.out)
    print(f"wrote {args.out}: {road.name}, {road.length_m:.1f} m x {road.dy_m * (road.ny - 1):.2f} m, "
          f"grid {road.dx_m:g} x {road.dy_m:g} m")
    return 0


def _cmd_plot(args: argparse.Namespace) -> int:
    from plant.roads.plot import plot_height_map
    road = make_road(args.road, length_m=args.length, seed=args.seed)
    x_range = (args.x_from, args.x_to) if args.x_from is not None and args.x_to is not None else None
    if x_range is not None and not x_range[0] < x_range[1]:
        raise PlantError(f"--from ({args.x_from}) must be less than --to ({args.x_to})")
    plot_height_map(road, args.out, x_range_m=x_range)
    print(f"wrote {args.out}")
    return 0


def add_roads_parser(sub: argparse._SubParsersAction, parser_class: type, positive_float, seed) -> None:
    """``plant roads`` and its three subcommands."""
    roads = sub.add_parser("roads", help="list the road families, export a road (OpenCRG) or plot it",
                           description="Road families and their parameters; any road as an OpenCRG file or a "
                           "height-map plot.")
    rsub = roads.add_subparsers(dest="roads_command", required=True, parser_class=parser_class)
    rl = rsub.add_parser("list", help="list the road families with their parameters and defaults",
                         description="Every road family --road accepts (a name, or FAMILY:KEY=VALUE,...) with its "
                         "parameters, their defaults and units; a .crg file path is accepted as well.")
    rl.add_argument("--brief", action="store_true", help="one line per family, without the parameters")
    rl.set_defaults(func=_cmd_list)
    for name, func, what in (("export", _cmd_export, "OpenCRG .crg file"), ("plot", _cmd_plot, "height-map PNG")):
        p = rsub.add_parser(name, help=f"write a road as a {what}",
                            description=f"Build ROAD as the plant drives it and write it as a {what}"
                            + (" (OpenCRG, readable by pycrg and any OpenCRG tool)." if name == "export" else
                               " (heights in colour over x and y; --from/--to zoom into a stretch)."))
        p.add_argument("road", help=ROAD_HELP)
        p.add_argument("--out", required=True, help=f"output {what}")
        p.add_argument("--length", type=positive_float, default=250.0, help="road length [m] (default 250)")
        p.add_argument("--seed", type=seed, default=None, help="seed of random roads")
        if name == "plot":
            p.add_argument("--from", dest="x_from", type=float, default=None, help="plot window start x [m]")
            p.add_argument("--to", dest="x_to", type=float, default=None, help="plot window end x [m]")
        p.set_defaults(func=func)
