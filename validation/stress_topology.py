r"""Stress test of the topology surgery: >= 1000 random scenes, count of failures (target 0).

Scenes come from ``tests/naive_topology.py::random_scene`` (the generator the property tests use):
1-8 clusters (circles, wobbly loops, squares, jittered polygons) placed at random or snapped next
to each other with a gap in ``[-0.4 d, 1.5 d]`` (shallow overlaps that cross, near-coincident
edges, contacts across the periodic boundary), holes near their cluster's rim, sometimes a stripe,
sometimes inverted (holes in a box-filling precipitate).

Two phases, each over ``N`` scenes:

1. **surgery** — one :meth:`Topology.apply` on the raw scene. A failure is an exception, an
   invalid front (:func:`sharpfront.validity.check_front`), a contact still due afterwards, or a
   change of the precipitate area (circles included) above 1e-12 relative.
2. **dynamics** — the repaired scene runs through :class:`sharpfront.Simulation` with
   ``Topology(validate=True)`` to t = 300 (area or reservoir closure, random supersaturation), so
   each scene goes through many events (merges, pinches, escapes, vanishings). A failure is an
   exception, a status other than "finished", or a drift of the conserved quantity above 1e-10.

3. **fine** — the surgery phase at a contact distance of many spacings, d = 1 with h = d/8,
   d/4, d/2 (by seed), where the jittered polygons have both sides within d nearly
   everywhere (seeds 0-599; 100 with ``--quick``); the same failure criteria, and an
   ``apply`` that took over 5 s of CPU counts as a failure too (the JSON has the largest CPU
   time and the count over 2 s). Third session (817f793, seeds 0-299): 216 clean, 17
   invalid, 3 exceptions (spatial hash), 64 with a refused contact left, 11 applies over 2 s
   CPU (up to 74 s); seeds 300-599: 225 clean, 17 invalid, 58 contacts, 7 over 2 s (up to
   97 s). Fourth session, with the morphological fallback (docs/topology.md section 11):
   600 of 600 clean. It was opt-in (``STRESS_FINE=1``) until then; the variable is no
   longer needed.
"""

from __future__ import annotations

import sys
import time
import traceback
from pathlib import Path

import numpy as np
from _common import SUITE_DIR, Claim, figure_path, script_main, write_json

sys.path.insert(0, str(SUITE_DIR.parent / "tests"))


def _surgery(seed, h=1.0):
    import naive_topology as naive

    from sharpfront.events import EventLog
    from sharpfront.topology import Topology
    from sharpfront.validity import check_front

    rng = np.random.default_rng(seed)
    f, _ = naive.random_scene(rng, L=60.0, h=h, max_overlap=float(rng.choice([0.0, 0.2, 0.4])))
    top = Topology()
    log = EventLog()
    A0 = f.precipitate_area()
    g, c = top.apply(f, 0.0, log, spacing=h)
    A1 = g.precipitate_area() + float(np.sum(c["sign"] * np.pi * c["radii"] ** 2))
    probs = check_front(g)
    if probs:
        return "invalid: " + "; ".join(probs[:3]), log.kind
    if top.needs_surgery(g, h):
        return "contact still due after apply", log.kind
    if abs(A1 - A0) > 1e-12 * max(A0, 1.0):
        return f"area changed by {abs(A1 - A0) / max(A0, 1.0):.3g} relative", log.kind
    return None, log.kind


def _surgery_fine(seed):
    """The surgery phase at h = d/8, d/4, d/2 (d = 1): the fine phase."""
    import naive_topology as naive

    from sharpfront.events import EventLog
    from sharpfront.topology import Topology
    from sharpfront.validity import check_front

    h = (0.125, 0.25, 0.5)[seed % 3]
    rng = np.random.default_rng(seed)
    f, _ = naive.random_scene(
        rng, L=60.0, h=h, d=1.0, max_overlap=float(rng.choice([0.0, 0.2, 0.4]))
    )
    top = Topology(contact_distance=1.0)
    log = EventLog()
    A0 = f.precipitate_area()
    t0 = time.process_time()
    g, c = top.apply(f, 0.0, log, spacing=h)
    cpu = time.process_time() - t0
    _FINE_CPU.append(cpu)
    A1 = g.precipitate_area() + float(np.sum(c["sign"] * np.pi * c["radii"] ** 2))
    slow = f" (apply took {cpu:.1f} s CPU)" if cpu > 5.0 else ""
    probs = check_front(g)
    if probs:
        return "invalid: " + "; ".join(probs[:3]) + slow, log.kind
    if top.needs_surgery(g, h):
        return "contact still due after apply" + slow, log.kind
    if abs(A1 - A0) > 1e-12 * max(A0, 1.0):
        return f"area changed by {abs(A1 - A0) / max(A0, 1.0):.3g} relative" + slow, log.kind
    kinds = [("morph " + k) if "morphological" in i else k for k, i in zip(log.kind, log.info)]
    return (f"slow: apply took {cpu:.1f} s CPU" if slow else None), kinds


_FINE_CPU: list = []  # CPU seconds of every fine-phase apply (the JSON reports the largest)


def _dynamics(seed, h=1.0, t_end=300.0):
    import naive_topology as naive

    from sharpfront import Params
    from sharpfront.events import EventLog
    from sharpfront.simulation import Simulation
    from sharpfront.topology import Topology

    rng = np.random.default_rng(seed)
    Lb = 60.0
    f, _ = naive.random_scene(rng, L=Lb, h=h, max_overlap=0.2)
    top = Topology(validate=True)
    f, circ = top.apply(f, 0.0, EventLog(), spacing=h)
    A = f.precipitate_area() + float(np.sum(circ["sign"] * np.pi * circ["radii"] ** 2))
    closure = "area" if rng.uniform() < 0.5 else "reservoir"
    eps = min(0.9, A / Lb**2 + 0.05 + rng.uniform(0.0, 0.15))
    p = Params(n_star=0.2, C=0.3125, eps=eps, L=Lb)
    sim = Simulation(f, p, closure=closure, spacing=h, topology=top, circles=circ, model="polygons")
    r = sim.run(t_end)
    if r.status != "finished":
        return f"status {r.status}: {r.message}", r.events.kind
    cons = r.area + (r.ng * Lb**2 if closure == "reservoir" else 0.0)
    drift = float(np.max(np.abs(cons - cons[0])) / abs(cons[0]))
    if drift > 1e-10:
        return f"conserved quantity drifted by {drift:.3g}", r.events.kind
    return None, r.events.kind


def _phase(fn, seeds):
    fails, kinds = [], {}
    t0 = time.perf_counter()
    for s in seeds:
        try:
            why, ks = fn(int(s))
        except Exception as exc:  # a crash is a failure to report, not to hide
            why, ks = f"{type(exc).__name__}: {exc} | {traceback.format_exc(limit=2)[-300:]}", []
        for k in ks:
            kinds[k] = kinds.get(k, 0) + 1
        if why:
            fails.append({"seed": int(s), "why": why})
    return fails, kinds, time.perf_counter() - t0


def run(quick: bool, out_dir: Path) -> list[Claim]:
    import matplotlib.pyplot as plt

    n = 200 if quick else 1000
    seeds = np.arange(n) + 7_000_000
    res = {}
    fine_seeds = np.arange(100 if quick else 600)
    phases = [
        ("surgery", _surgery, seeds),
        ("dynamics", _dynamics, seeds),
        ("fine", _surgery_fine, fine_seeds),
    ]
    for name, fn, sd in phases:
        fails, kinds, wall = _phase(fn, sd)
        res[name] = {"n": len(sd), "failures": fails, "events": kinds, "wall_s": wall}
        print(f"{name}: {len(fails)} failures of {len(sd)} scenes in {wall:.1f} s; events {kinds}")
    cpu = np.asarray(_FINE_CPU)
    res["fine"]["apply_cpu_max_s"] = float(cpu.max()) if cpu.size else 0.0
    res["fine"]["apply_cpu_over_2s"] = int(np.sum(cpu > 2.0))
    print(
        f"fine: largest apply {res['fine']['apply_cpu_max_s']:.2f} s CPU, "
        f"{res['fine']['apply_cpu_over_2s']} over 2 s"
    )
    fig = figure_path(out_dir, "stress_events")
    fg, axes = plt.subplots(1, len(res), figsize=(4.5 * len(res), 3.2))
    for ax, name in zip(axes, res):
        k = res[name]["events"]
        ax.bar(list(k), list(k.values()))
        ax.set_title(
            f"{name}: {res[name]['n']} scenes, {len(res[name]['failures'])} failures", fontsize=9
        )
        ax.tick_params(axis="x", rotation=45, labelsize=7)
    fg.tight_layout()
    fg.savefig(fig, dpi=110)
    plt.close(fg)
    write_json(out_dir, "stress_topology", res)
    return [
        Claim.check(
            f"{name}: failures over {res[name]['n']} random scenes",
            len(res[name]["failures"]),
            0,
            0,
            figures=[fig],
            details=f"{sum(res[name]['events'].values())} events {res[name]['events']}; "
            f"wall {res[name]['wall_s']:.1f} s; first failures {res[name]['failures'][:3]}",
        )
        for name in res
    ]


if __name__ == "__main__":
    raise SystemExit(script_main(run, __file__))
