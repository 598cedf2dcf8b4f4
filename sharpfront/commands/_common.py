"""Argument helpers shared by sub-commands."""

from __future__ import annotations

import argparse


def add_params_arguments(parser: argparse.ArgumentParser) -> None:
    """Add scaled (--n-star) or physical (--force-ratio, --b) parameter options."""
    g = parser.add_argument_group("parameters (scaled, or physical with --force-ratio)")
    g.add_argument("--n-star", type=float, default=None, help="n*, in (0, 1) (default 0.2)")
    g.add_argument("--C", type=float, default=None, help="C > 0 (default 0.3125)")
    g.add_argument("--eps", type=float, default=None, help="area fraction, in (0, 1) (default 0.3)")
    g.add_argument("--L", type=float, default=None, help="box side > 0 (default 500)")
    g.add_argument("--force-ratio", type=float, default=None, help="F0/mg > 1 (physical input)")
    g.add_argument("--b", type=float, default=None, help="screening factor b > 0 (default 8/9)")


def params_from_args(args: argparse.Namespace):
    """Build :class:`sharpfront.Params` from parsed options (validating them)."""
    from ..params import Params

    C = 0.3125 if args.C is None else args.C
    eps = 0.3 if args.eps is None else args.eps
    L = 500.0 if args.L is None else args.L
    if args.force_ratio is not None:
        if args.n_star is not None:
            raise ValueError("give either --n-star or --force-ratio, not both")
        b = 8.0 / 9.0 if args.b is None else args.b
        return Params.from_physical(args.force_ratio, b, C, eps, L)
    if args.b is not None:
        raise ValueError("--b needs --force-ratio")
    n_star = 0.2 if args.n_star is None else args.n_star
    return Params(n_star=n_star, C=C, eps=eps, L=L)
