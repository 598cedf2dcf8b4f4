"""``sharpfront resume RUN``: continue a run from its last snapshot."""

from __future__ import annotations

NAME = "resume"
HELP = "continue an interrupted run from its last snapshot (same result as an uninterrupted run)"


def configure(parser):
    parser.add_argument("run_dir", metavar="RUN", help="run folder written by 'sharpfront run'")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")


def main(args) -> int:
    from ..runner import resume
    from .run import report

    try:
        res = resume(
            args.run_dir, progress=not args.no_progress, plots=False if args.no_plots else None
        )
    except KeyboardInterrupt:
        print("\ninterrupted; continue with: sharpfront resume " + str(args.run_dir))
        return 130
    return report(res)
