"""``sharpfront plot RUN``: (re)make the figures and the animation of a run folder."""

from __future__ import annotations

NAME = "plot"
HELP = "make the figures of a run folder (snapshots, n_g(t), scaling, sizes, animation)"


def configure(parser):
    parser.add_argument("run_dir", metavar="RUN", help="run folder written by 'sharpfront run'")
    parser.add_argument("--no-animation", action="store_true", help="skip the animation")
    parser.add_argument("--max-frames", type=int, default=60, help="animation frames at most")


def main(args) -> int:
    from ..plotting import plot_run
    from ..storage import RunFolder

    RunFolder(args.run_dir).read_metadata()  # a clear error when it is not a run folder
    if args.max_frames < 1:
        raise ValueError(f"--max-frames = {args.max_frames}; allowed range: >= 1")
    for p in plot_run(args.run_dir, animation=not args.no_animation, max_frames=args.max_frames):
        print(p)
    return 0
