import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from sharpfront import scenes  # noqa: E402
from sharpfront.events import EventLog  # noqa: E402
from sharpfront.front import FrontState  # noqa: E402
from sharpfront.plotting import (  # noqa: E402
    _loops_for_view,
    _winding_count,
    animate_run,
    fit_power_law,
    front_path,
    plot_cluster_count,
    plot_front,
    plot_mean_radius,
    plot_ng,
    plot_run,
    plot_size_distribution,
    wagner_2d,
)
from sharpfront.scenefile import validate_scene  # noqa: E402
from sharpfront.storage import RunFolder  # noqa: E402

L = 100.0
N_PIX = 240


def white_fraction(obj):
    fig = Figure(figsize=(N_PIX / 100, N_PIX / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    plot_front(obj, ax=ax, L=L)
    ax.axis("off")
    fig.patch.set_facecolor("black")
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    img = np.asarray(canvas.buffer_rgba())[..., 0].astype(float) / 255.0
    assert img.shape == (N_PIX, N_PIX)
    return img.mean()


def cases(rng):
    stripe = scenes.stripe(L, 30.0, amplitude=5.0, q=2)
    return {
        "circle across boundary": scenes.circle(L, 20.0, center=(3.0, 98.0)),
        "cluster with hole": scenes.cluster_with_hole(L, 30.0, 10.0, offset=(6.0, -3.0)),
        "stripe": stripe,
        "inverted stripe": FrontState.from_curves(
            [stripe.curve(c)[::-1] for c in range(stripe.n_curves)], L, winding=-stripe.winding
        ),
        "vertical stripe": scenes.stripe(L, 20.0, amplitude=3.0, q=1, direction="y"),
        "holes in precipitate": scenes.holes_in_precipitate(L, 12, (3.0, 9.0), rng),
        "random circles": scenes.random_circles(
            L, 0.25, radius_sampler=lambda g, n: g.uniform(3.0, 8.0, n), rng=rng
        ),
        "empty": FrontState.empty(L),
        "full": FrontState.empty(L, background=1),
    }


def test_rendered_white_area_equals_precipitate_area(rng):
    """End-to-end: the Agg-rendered white fraction equals A/L^2 within the pixel-edge bound."""
    for name, f in cases(rng).items():
        frac = white_fraction(f)
        exact = f.precipitate_area() / L**2
        per = float(np.sum(f.perimeters())) if f.n_curves else 0.0
        tol = 0.5 * per * (L / N_PIX) / L**2 + 1e-3
        assert abs(frac - exact) < tol, (name, frac, exact, tol)


def test_winding_count_is_the_indicator(rng):
    """Winding count + far constant is 0/1 and equals exact point membership."""
    g = (np.arange(50) + 0.5) * L / 50
    pts = np.column_stack([a.ravel() for a in np.meshgrid(g, g)])
    c = scenes.cluster_with_hole(L, 30.0, 10.0, offset=(6.0, -3.0), center=(50.0, 50.0))
    loops, wraps = _loops_for_view({"front_points": c.points, "front_offsets": c.offsets,
                                    "front_winding": c.winding}, L)  # fmt: skip
    assert not wraps
    cnt = _winding_count(pts, loops)
    d_out = np.hypot(*(pts - 50.0).T)
    d_in = np.hypot(*(pts - (56.0, 47.0)).T)
    exact = (d_out < 30.0) & (d_in > 10.0)
    near = (np.abs(d_out - 30) < 0.3) | (np.abs(d_in - 10) < 0.3)
    assert set(np.unique(cnt)) <= {0, 1}
    np.testing.assert_array_equal(cnt[~near] == 1, exact[~near])


def test_circles_and_holes_as_tuples():
    centers = np.array([[10.0, 10.0], [99.0, 50.0], [50.0, 50.0]])
    radii = np.array([5.0, 8.0, 20.0])
    sign = np.array([1, 1, 1])
    frac = white_fraction({"L": L, "circle_centers": centers, "circle_radii": radii,
                           "circle_sign": sign})  # fmt: skip
    assert abs(frac - np.pi * np.sum(radii**2) / L**2) < 5e-3
    # a hole (sign -1) inside the big circle
    frac2 = white_fraction(
        {"L": L, "circle_centers": np.vstack([centers, [50.0, 50.0]]),
         "circle_radii": np.append(radii, 10.0), "circle_sign": np.append(sign, -1)}
    )  # fmt: skip
    assert abs(frac2 - np.pi * (np.sum(radii**2) - 100.0) / L**2) < 5e-3
    with pytest.raises(ValueError, match="L is required"):
        front_path((centers, radii))


def test_wagner_distribution_normalised_with_unit_mean():
    from scipy.integrate import quad

    norm = quad(wagner_2d, 0.0, 2.0, limit=200)[0]
    mean = quad(lambda u: u * wagner_2d(u), 0.0, 2.0, limit=200)[0]
    assert norm == pytest.approx(1.0, abs=1e-10)
    assert mean == pytest.approx(1.0, abs=1e-10)  # <R> = R_c under area conservation
    assert wagner_2d(np.array([2.0, 3.0, -1.0])).tolist() == [0.0, 0.0, 0.0]
    # the peak: d/du log P = 1/u + 4/(2-u) - 4/(2-u)^2 = 0  <=>  4 - 3u^2 = 0
    u = np.linspace(0.5, 1.9, 1_400_001)
    assert u[np.argmax(wagner_2d(u))] == pytest.approx(2.0 / math.sqrt(3.0), abs=2e-6)


def test_fit_power_law_exact():
    t = np.geomspace(1, 1e4, 30)
    b, a = fit_power_law(t, 3.0 * t**-1.0)
    assert b == pytest.approx(-1.0, abs=1e-12) and a == pytest.approx(3.0, rel=1e-12)
    assert math.isnan(fit_power_law(t[:2], t[:2])[0])


def test_series_plots_return_artists_and_fits():
    import matplotlib.pyplot as plt

    t = np.geomspace(1, 1e4, 60)
    series = {"t": t, "clusters": np.maximum(1, np.round(1e4 / t)).astype(int),
              "mean_radius": 2.0 * t**0.5, "ng": 0.05 + 0.1 / np.sqrt(t)}  # fmt: skip
    fig, ax = plt.subplots()
    line = plot_cluster_count(series, ax=ax)
    assert line.axes is ax and line.fitted_exponent == pytest.approx(-1.0, abs=0.02)
    line = plot_mean_radius(series, ax=ax)
    assert line.fitted_exponent == pytest.approx(0.5, abs=1e-9)
    from sharpfront.plotting import run_summary

    summ = run_summary(series)
    assert summ["exponent_mean_radius"] == pytest.approx(0.5, abs=1e-9)
    assert summ["exponent_clusters"] == pytest.approx(-1.0, abs=0.02)
    assert summ["fit_window"][0] >= 4.0  # after N fell to a quarter of N(1) = 1e4
    log = EventLog()
    for te in (5.0, 50.0):
        log.append(te, "vanish", [1])
    log.append(7.0, "merge", [1, 2], [3])
    from sharpfront import Params

    ln = plot_ng(series, log, Params(0.2, 0.3125, 0.3, 100.0), ax=ax)
    assert ln.get_xdata().size == t.size
    assert any("disappearances (2)" in tx.get_text() for tx in ax.get_legend().get_texts())
    bars = plot_size_distribution(np.random.default_rng(0).uniform(1, 3, 500), ax=ax)
    assert len(bars) == 24
    with pytest.raises(ValueError, match="radii"):
        plot_size_distribution([])
    plt.close("all")


def _fake_run(tmp_path, n_snap=5):
    scene = validate_scene(
        {
            "params": {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": L},
            "initial": {"generator": "circle", "args": {"radius": 10.0}},
            "run": {"t_end": 4.0, "output": "fixed", "interval": 1.0},
        }
    )
    folder = RunFolder.create(tmp_path / "run", {"status": "finished"}, scene)
    rows = ["t,ng,clusters,holes,area,perimeter,mean_radius"]
    rng = np.random.default_rng(1)
    for i in range(n_snap):
        r = rng.uniform(2, 6, 20 - 2 * i)
        c = rng.uniform(0, L, (r.size, 2))
        folder.write_snapshot(folder.snapshot_path(i), {"t": np.float64(i), "ng": np.float64(0.06),
                              "L": np.float64(L), "circle_centers": c, "circle_radii": r,
                              "circle_sign": np.ones(r.size, np.int64)})  # fmt: skip
        rows.append(f"{float(i)},0.06,{r.size},0,1.0,1.0,{r.mean()}")
    (folder.path / "series.csv").write_text("\n".join(rows) + "\n")
    (folder.path / "events.csv").write_text(",".join(EventLog.CSV_HEADER) + "\n")
    return folder


def test_plot_run_and_animation(tmp_path):
    from PIL import Image

    folder = _fake_run(tmp_path)
    files = plot_run(folder.path, animation=True, max_frames=3)
    names = {p.name for p in files}
    assert {"snapshots.png", "ng.png", "scaling.png", "final.png", "animation.gif"} <= names
    import json

    summ = json.loads((folder.path / "plots" / "summary.json").read_text())
    assert summ["clusters_start"] == 20 and summ["clusters_end"] == 12 and summ["t_end"] == 4.0
    assert "size_distribution.png" in names  # last snapshot has 12 clusters
    with Image.open(folder.path / "plots" / "animation.gif") as im:
        assert im.n_frames == 3
    out = animate_run(folder.path, path=tmp_path / "a.gif", max_frames=10, mp4=False)
    assert out == [tmp_path / "a.gif"]
    with Image.open(out[0]) as im:
        assert im.n_frames == 5
