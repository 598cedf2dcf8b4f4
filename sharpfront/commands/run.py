"""``sharpfront run [SCENE]``: run a scene file (or a built-in scene) into a run folder."""

from __future__ import annotations

NAME = "run"
HELP = "run a scene (TOML file or built-in name; default: the built-in default scene)"


def configure(parser):
    parser.add_argument(
        "scene", nargs="?", default=None, help="scene TOML file or built-in scene name"
    )
    parser.add_argument("--out", default=None, help="run folder (default runs/<name>-<time>)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="TABLE.KEY=VALUE",
        help="override a scene value, e.g. --set run.t_end=100 (TOML syntax for VALUE)",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.add_argument("--no-animation", action="store_true", help="skip the animation")
    parser.add_argument("--list", action="store_true", help="list the built-in scenes and exit")
    parser.add_argument(
        "--print-scene", action="store_true", help="print the complete scene as TOML and exit"
    )


def apply_overrides(scene: dict, overrides) -> dict:
    """Apply ``TABLE.KEY=VALUE`` overrides (VALUE in TOML syntax; bare words are strings)."""
    import tomllib

    for item in overrides:
        if "=" not in item:
            raise ValueError(f"--set {item!r}: expected TABLE.KEY=VALUE")
        key, value = item.split("=", 1)
        parts = key.strip().split(".")
        if len(parts) < 2 or not all(parts):
            raise ValueError(f"--set {item!r}: the key must be TABLE.KEY, e.g. run.t_end")
        try:
            v = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            v = value.strip()
        d = scene
        for p in parts[:-1]:
            d = d.setdefault(p, {})
            if not isinstance(d, dict):
                raise ValueError(f"--set {item!r}: {p!r} is not a table")
        d[parts[-1]] = v
    return scene


def _raw_scene(name):
    """The scene file's dict before validation (so overrides can be applied first)."""
    import tomllib
    from pathlib import Path

    from ..scenefile import DEFAULT_SCENE, builtin_scenes

    name = DEFAULT_SCENE if name is None else name
    path = Path(name)
    if not path.exists() and str(name) in builtin_scenes():
        path = builtin_scenes()[str(name)]
    if not path.exists():
        raise FileNotFoundError(
            f"scene file {str(name)!r} not found (built-in scenes: {', '.join(builtin_scenes())})"
        )
    with open(path, "rb") as fh:
        try:
            return tomllib.load(fh), path
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{path}: TOML syntax error: {exc}") from exc


def main(args) -> int:
    import tomllib
    from pathlib import Path

    from ..scenefile import builtin_scenes, dumps, validate_scene

    if args.list:
        for name, path in builtin_scenes().items():
            with open(path, "rb") as fh:
                desc = tomllib.load(fh).get("scene", {}).get("description", "")
            print(f"{name:<16} {desc}")
        return 0
    raw, path = _raw_scene(args.scene)
    apply_overrides(raw, args.set)
    scene = validate_scene(raw, str(path))
    ini = scene["initial"]
    if ini["generator"] == "file" and not Path(ini["path"]).is_absolute():
        ini["path"] = str((path.parent / ini["path"]).resolve())
    if args.no_animation:
        scene["output"]["animation"] = False
    if args.print_scene:
        print(dumps(scene), end="")
        return 0
    from ..runner import run_scene

    try:
        res = run_scene(
            scene,
            out_dir=args.out,
            progress=not args.no_progress,
            plots=False if args.no_plots else None,
        )
    except FileExistsError as exc:
        raise ValueError(str(exc)) from exc
    except KeyboardInterrupt:
        print("\ninterrupted; continue with: sharpfront resume <run folder>")
        return 130
    return report(res)


def report(res) -> int:
    """Print a short summary of a RunResult; exit status 0 when it reached its end."""
    s = res.series
    print(f"run folder : {res.run_dir}")
    print(f"status     : {res.status}{(' - ' + res.message) if res.message else ''}")
    if s["t"].size:
        print(
            f"t = {s['t'][-1]:.6g}   n_g = {s['ng'][-1]:.6g}   clusters = {int(s['clusters'][-1])}"
            f"   holes = {int(s['holes'][-1])}   events = {len(res.events)}"
        )
    print(f"wall time  : {res.wall_time:.1f} s")
    for p in res.plots:
        print(f"plot       : {p}")
    return 0 if res.success else 1
