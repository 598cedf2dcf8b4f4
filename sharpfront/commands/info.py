"""``sharpfront info``: print the derived quantities of a parameter set."""

from __future__ import annotations

import json

from ._common import add_params_arguments, params_from_args

NAME = "info"
HELP = "print derived quantities (mu, ng_eq, equilibrium radii, R_min, coexistence window)"


def configure(parser):
    add_params_arguments(parser)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")


def main(args) -> int:
    from ..params import coexistence_window, naive_coexistence_window

    p = params_from_args(args)
    info = p.summary()
    b = 8.0 / 9.0 if args.b is None else args.b
    info["b"] = b
    info["coexistence_window_force_ratio"] = coexistence_window(b, p.C, p.eps)
    info["naive_window_force_ratio"] = naive_coexistence_window(b)
    info["force_ratio"] = 1.0 / (1.0 - b * p.n_star)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    width = max(map(len, info))
    for k, v in info.items():
        if isinstance(v, float):
            v = f"{v:.10g}"
        elif isinstance(v, tuple):
            v = "(" + ", ".join(f"{x:.10g}" for x in v) + ")"
        print(f"{k:<{width}}  {v}")
    return 0
