"""``sharpfront validate``: run the validation suite and write the report (issue #6)."""

from __future__ import annotations

NAME = "validate"
HELP = "run the validation suite (validation/*.py of the source checkout) and write a report"


def configure(parser):
    parser.add_argument("--quick", action="store_true", help="quick suite (a few minutes)")
    parser.add_argument("--json", metavar="PATH", default=None, help="write all results as JSON")
    parser.add_argument(
        "--report",
        metavar="PATH",
        default=None,
        help="Markdown report (default OUT/report.md; docs/validation.md for the committed one)",
    )
    parser.add_argument(
        "--figures-dir",
        metavar="DIR",
        default=None,
        help="copy the figures there and link the copies (default: next to a report outside "
        "OUT, in <report-stem>_figures/)",
    )
    parser.add_argument(
        "--suite-dir", metavar="DIR", default=None, help="the validation/ folder (default: found)"
    )
    parser.add_argument(
        "--out", metavar="DIR", default=None, help="output root (default SUITE_DIR/out)"
    )
    parser.add_argument(
        "--only", nargs="+", metavar="NAME", default=None, help="run only these scripts"
    )
    parser.add_argument("--list", action="store_true", help="list the scripts and exit")
    parser.add_argument(
        "--timeout", type=float, default=None, help="per-script time limit in seconds"
    )
    parser.add_argument(
        "--in-process", action="store_true", help="run scripts in this process (debugging)"
    )
    parser.add_argument(
        "--note", metavar="TEXT", default="", help="free text for the report header"
    )


def _load() -> str:
    """The 1/5/15-minute load averages as text ("n/a" where the platform has none)."""
    import os

    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except (AttributeError, OSError):  # pragma: no cover - Windows
        return "n/a"


def main(args) -> int:
    import sys
    from pathlib import Path

    from .. import validation_suite as vs

    suite = vs.find_suite_dir(args.suite_dir)
    scripts = vs.discover_scripts(suite, args.only)
    if args.list:
        for p in scripts:
            print(f"{p.stem:<28} {vs.topic_of(p.stem)}")
        return 0
    if not scripts:
        raise FileNotFoundError(f"no validation scripts found in {suite}")
    if args.timeout is not None and not args.timeout > 0:
        raise ValueError(f"--timeout = {args.timeout!r}; allowed range: > 0 seconds")
    out_root = Path(args.out) if args.out else suite / "out"
    import datetime as dt
    import os

    t_start = dt.datetime.now(dt.UTC).strftime("%H:%M")
    load_start = _load()
    results = vs.run_suite(
        scripts,
        quick=args.quick,
        out_root=out_root,
        timeout=args.timeout,
        isolate=not args.in_process,
        progress=lambda s: print(s, flush=True),
    )
    report = Path(args.report) if args.report else out_root / "report.md"
    figdir = args.figures_dir
    if figdir is None:
        try:
            report.resolve().relative_to(out_root.resolve())
        except ValueError:  # the report lives outside the (git-ignored) output folder
            figdir = report.parent / f"{report.stem}_figures"
    command = "sharpfront " + " ".join(sys.argv[1:]) if sys.argv[1:2] == ["validate"] else ""
    t_end = dt.datetime.now(dt.UTC).strftime("%H:%M")
    load = (
        f"run {t_start}-{t_end} UTC; load average (1/5/15 min) {load_start} at the start, "
        f"{_load()} at the end, on {os.cpu_count()} logical CPUs"
    )
    notes = f"{args.note.strip()}; {load}" if args.note.strip() else load
    vs.write_report(
        results, report, quick=args.quick, figures_dir=figdir, command=command, notes=notes
    )
    print(f"report: {report}")
    if args.json:
        vs.write_json(results, args.json, quick=args.quick)
        print(f"json: {args.json}")
    n = sum(len(r.claims) for r in results)
    n_ok = sum(c.passed for r in results for c in r.claims)
    bad = [r.script for r in results if r.failed]
    skipped = [r.script for r in results if r.status == "skipped"]
    print(f"{n_ok}/{n} claims passed" + (f"; failing scripts: {', '.join(bad)}" if bad else "")
          + (f"; skipped (no claims): {', '.join(skipped)}" if skipped else ""))  # fmt: skip
    return 0 if not bad else 1
