"""``sharpfront bench``: run the benchmark scripts (validation/bench_*.py) and summarise them."""

from __future__ import annotations

NAME = "bench"
HELP = "run the benchmarks (validation/bench_*.py) and write a JSON + Markdown summary"


def configure(parser):
    parser.add_argument("--quick", action="store_true", help="short benchmark runs")
    parser.add_argument(
        "--json", metavar="PATH", default=None, help="summary JSON (default OUT/bench.json)"
    )
    parser.add_argument(
        "--markdown",
        metavar="PATH",
        default=None,
        help="Markdown summary (default OUT/performance.md; e.g. docs/performance.md)",
    )
    parser.add_argument("--figures-dir", metavar="DIR", default=None, help="copy figures there")
    parser.add_argument("--suite-dir", metavar="DIR", default=None, help="the validation/ folder")
    parser.add_argument("--out", metavar="DIR", default=None, help="output root (SUITE_DIR/out)")
    parser.add_argument("--only", nargs="+", metavar="NAME", default=None, help="these only")
    parser.add_argument("--list", action="store_true", help="list the benchmarks and exit")
    parser.add_argument("--timeout", type=float, default=None, help="per-benchmark limit [s]")


def main(args) -> int:
    import json
    import sys
    from pathlib import Path

    from .. import validation_suite as vs

    suite = vs.find_suite_dir(args.suite_dir)
    scripts = vs.discover_benchmarks(suite, args.only)
    if args.list:
        for p in scripts:
            print(p.stem)
        return 0
    if not scripts:
        raise FileNotFoundError(f"no bench_*.py scripts found in {suite}")
    if args.timeout is not None and not args.timeout > 0:
        raise ValueError(f"--timeout = {args.timeout!r}; allowed range: > 0 seconds")
    out_root = Path(args.out) if args.out else suite / "out"
    results = vs.run_benchmarks(
        scripts, args.quick, out_root, timeout=args.timeout, progress=lambda s: print(s, flush=True)
    )
    js = Path(args.json) if args.json else out_root / "bench.json"
    js.parent.mkdir(parents=True, exist_ok=True)
    doc = {
        "machine": vs.machine_info(),
        "quick": args.quick,
        "benchmarks": [r.to_dict() for r in results],
    }
    js.write_text(json.dumps(vs.to_jsonable(doc), indent=2))
    md = Path(args.markdown) if args.markdown else out_root / "performance.md"
    figdir = args.figures_dir
    if figdir is None:
        try:
            md.resolve().relative_to(out_root.resolve())
        except ValueError:
            figdir = md.parent / f"{md.stem}_figures"
    command = "sharpfront " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["bench"] else ""
    vs.write_bench_report(results, md, args.quick, figures_dir=figdir, command=command)
    print(f"summary: {js}\nmarkdown: {md}")
    bad = [r.script for r in results if r.status != "ok"]
    if bad:
        print(f"failed benchmarks: {', '.join(bad)}")
    return 0 if not bad else 1
