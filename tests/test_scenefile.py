import math
import tomllib

import numpy as np
import pytest

from sharpfront.scenefile import (
    SceneError,
    builtin_scenes,
    dumps,
    load_scene,
    output_times,
    params_from_scene,
    radius_sampler_from_spec,
    validate_scene,
)


def minimal(**over):
    s = {
        "params": {"n_star": 0.2, "C": 0.3125, "eps": 0.3, "L": 200.0},
        "initial": {"generator": "circle", "args": {"radius": 20.0}},
        "run": {"t_end": 10.0, "output": "fixed", "interval": 1.0},
    }
    for k, v in over.items():
        table, key = k.split("__")
        s.setdefault(table, {})[key] = v
    return s


def problems_of(scene):
    with pytest.raises(SceneError) as e:
        validate_scene(scene)
    return e.value.problems, str(e.value)


def test_builtin_scenes_validate_and_include_the_required_ones():
    names = set(builtin_scenes())
    assert {"default", "ripening", "ostwald", "upquench", "single_cluster", "hole_escape"} <= names
    for name in names:
        s = load_scene(name)
        assert s["scene"]["name"] == name
        t = output_times(s)
        assert t[0] == 0.0 and t[-1] == s["run"]["t_end"] and np.all(np.diff(t) > 0)


def test_defaults_filled_and_validated_copy():
    raw = minimal()
    s = validate_scene(raw)
    assert s["model"]["closure"] == "area" and s["model"]["kind"] == "auto"
    assert s["run"]["seed"] == 0 and s["output"]["plots"] is True
    assert "model" not in raw  # input not modified
    assert validate_scene(s) == s  # idempotent: a validated scene validates to itself
    for name in builtin_scenes():
        v = load_scene(name)
        assert validate_scene(v) == v
    assert params_from_scene(s).ng_eq == pytest.approx(0.05)


def test_dumps_roundtrip_through_tomllib():
    s = validate_scene(
        minimal(
            scene__description='quote " backslash \\ newline\n tab\t ü',
            run__seed=12,
        )
    )
    s["initial"] = {
        "generator": "random_circles",
        "path": None,
        "args": {
            "area_fraction": 0.1,
            "radius_sampler": {"distribution": "uniform", "low": 1.0, "high": 2.0},
        },
    }
    text = dumps(s)
    back = tomllib.loads(text)
    again = validate_scene(back)
    assert again == s
    # floats keep every bit
    x = 0.1 + 0.2
    assert tomllib.loads(dumps({"a": {"x": x}}))["a"]["x"] == x
    assert tomllib.loads(dumps({"a": {"x": math.inf, "y": [1, 2.5]}}))["a"] == {
        "x": math.inf,
        "y": [1, 2.5],
    }


def test_unknown_key_names_key_allowed_and_suggestion():
    p, msg = problems_of(minimal(run__t_ennd=5.0))
    assert len(p) == 1
    assert "run.'t_ennd'" in msg and "t_end" in msg and "did you mean 't_end'" in msg
    p, msg = problems_of({**minimal(), "parms": {}})
    assert "unknown table" in msg and "params" in msg


def test_wrong_type_and_range_name_key_and_allowed_values():
    _, msg = problems_of(minimal(params__L="big"))
    assert "params.L = 'big'" in msg and "a number > 0" in msg
    _, msg = problems_of(minimal(params__n_star=1.5))
    assert "params.n_star = 1.5" in msg and "< 1" in msg
    _, msg = problems_of(minimal(model__closure="fixed"))
    assert "model.closure" in msg and "'area', 'reservoir'" in msg
    _, msg = problems_of(minimal(run__seed=1.5))
    assert "run.seed" in msg and "an integer" in msg
    _, msg = problems_of(minimal(output__plots="yes"))
    assert "output.plots" in msg and "true or false" in msg
    _, msg = problems_of(minimal(run__t_end=True))
    assert "run.t_end = True" in msg


def test_all_problems_reported_together():
    p, _ = problems_of(minimal(params__L=-1.0, model__kind="blobs", run__seed=-2))
    assert len(p) == 3


def test_missing_required():
    s = minimal()
    del s["params"]["eps"]
    _, msg = problems_of(s)
    assert "missing key params.eps" in msg
    _, msg = problems_of({"params": minimal()["params"], "run": minimal()["run"]})
    assert "missing table [initial]" in msg


def test_params_consistency_is_checked():
    _, msg = problems_of(minimal(params__eps=0.01))
    assert "params:" in msg and "coexistence" in msg
    s = minimal()
    del s["params"]["n_star"]
    s["params"].update(force_ratio=1.2, b=8 / 9)
    v = validate_scene(s)
    assert params_from_scene(v).n_star == pytest.approx((1 - 1 / 1.2) / (8 / 9))
    s["params"]["n_star"] = 0.2
    _, msg = problems_of(s)
    assert "either n_star or force_ratio" in msg


def test_generator_and_its_arguments_checked():
    _, msg = problems_of(minimal(initial__generator="circel"))
    assert "initial.generator = 'circel'" in msg and "did you mean 'circle'" in msg
    s = minimal()
    s["initial"]["args"] = {"radius": 20.0, "radus": 3}
    _, msg = problems_of(s)
    assert "initial.args.'radus'" in msg
    s["initial"]["args"] = {}
    _, msg = problems_of(s)
    assert "missing key initial.args.radius" in msg
    s["initial"]["args"] = {"radius": 5.0, "L": 3.0}
    _, msg = problems_of(s)
    assert "initial.args.L is supplied by the runner" in msg


def test_circles_model_needs_circle_generator():
    _, msg = problems_of(minimal(model__kind="circles"))
    assert "model.kind = 'circles' needs circles" in msg


def test_radii_generator_rules():
    s = minimal()
    s["initial"] = {"generator": "radii", "args": {"n": 10}}
    _, msg = problems_of(s)
    assert "give both n and radius_sampler" in msg
    s["initial"]["args"]["radius_sampler"] = {"distribution": "gauss", "mean": 1}
    _, msg = problems_of(s)
    assert "distribution = 'gauss'" in msg and "uniform" in msg
    s["initial"]["args"]["radius_sampler"] = {"distribution": "uniform", "low": 5, "high": 15}
    validate_scene(s)
    s["model"] = {"coalescence": True}
    _, msg = problems_of(s)
    assert "coalescence needs centres" in msg


def test_output_time_rules():
    _, msg = problems_of(minimal(run__output="log"))
    assert "missing key run.t_first" in msg and "run.interval is only used" in msg
    s = minimal()
    s["run"] = {"t_end": 10.0, "output": "list", "times": [1.0, 0.5]}
    _, msg = problems_of(s)
    assert "strictly increasing" in msg
    s["run"]["times"] = [1.0, 20.0]
    _, msg = problems_of(s)
    assert "within [0, run.t_end]" in msg


def test_output_times_values():
    s = validate_scene(minimal())
    np.testing.assert_allclose(output_times(s), np.arange(11.0))
    s = validate_scene(
        {**minimal(), "run": {"t_end": 100.0, "output": "log", "t_first": 1.0, "factor": 10.0}}
    )
    np.testing.assert_allclose(output_times(s), [0, 1, 10, 100])
    s = validate_scene(
        {**minimal(), "run": {"t_end": 50.0, "output": "log", "t_first": 1.0, "factor": 2.0}}
    )
    np.testing.assert_allclose(output_times(s), [0, 1, 2, 4, 8, 16, 32, 50])
    s = validate_scene({**minimal(), "run": {"t_end": 5.0, "output": "list", "times": [2.0, 3.0]}})
    np.testing.assert_allclose(output_times(s), [0, 2, 3, 5])


def test_radius_sampler(rng):
    f = radius_sampler_from_spec({"distribution": "uniform", "low": 5.0, "high": 15.0})
    r = f(rng, 10_000)
    assert r.min() >= 5 and r.max() < 15 and abs(r.mean() - 10) < 0.2
    g = radius_sampler_from_spec({"distribution": "lognormal", "mean": 10.0, "sigma": 0.3})
    r = g(rng, 20_000)
    assert np.all(r > 0) and abs(r.mean() - 10) < 0.1
    h = radius_sampler_from_spec({"distribution": "normal", "mean": 3.0, "std": 3.0})
    assert np.all(h(rng, 1000) > 0.03)
    with pytest.raises(ValueError, match="need 0 < low < high"):
        radius_sampler_from_spec({"distribution": "uniform", "low": 5.0, "high": 1.0})
    with pytest.raises(ValueError, match="missing key radius_sampler.high"):
        radius_sampler_from_spec({"distribution": "uniform", "low": 5.0})
    with pytest.raises(TypeError):
        radius_sampler_from_spec(3.0)


def test_load_scene_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="built-in scenes"):
        load_scene(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[run\nt_end = 1")
    with pytest.raises(SceneError, match="TOML syntax error"):
        load_scene(bad)
    with pytest.raises(TypeError):
        validate_scene([1, 2])


def test_file_generator_path_resolved_relative_to_scene(tmp_path):
    np.savez(tmp_path / "init.npz", radii=np.array([1.0, 2.0]))
    s = minimal()
    s["initial"] = {"generator": "file", "path": "init.npz"}
    (tmp_path / "s.toml").write_text(dumps(s))
    v = load_scene(tmp_path / "s.toml")
    assert v["initial"]["path"] == str(tmp_path / "init.npz")
    s["initial"]["args"] = {"x": 1}
    _, msg = problems_of(s)
    assert "initial.args is not used" in msg


def test_continuum_generator_arguments():
    s = minimal()
    s["initial"] = {"generator": "continuum", "args": {"t_start": 5.0, "N": 64, "levle": 0.5}}
    _, msg = problems_of(s)
    assert "initial.args.'levle'" in msg and "did you mean 'level'" in msg
    s["initial"]["args"] = {"t_start": 50.0, "N": 63, "level": 1.5}
    p, msg = problems_of(s)
    assert "even integer" in msg and "0 < t_start < run.t_end" in msg and "0 < level < 1" in msg
    s["initial"]["args"] = {"t_start": 5.0}
    assert validate_scene(s)["initial"]["args"] == {"t_start": 5.0}


def test_guide_documents_every_scene_key():
    from pathlib import Path

    from sharpfront.scenefile import CONTINUUM_ARGS, SCHEMA

    guide = (Path(__file__).parent.parent / "docs" / "guide.md").read_text()
    for table, keys in SCHEMA.items():
        assert f"### `[{table}]`" in guide, table
        for key in keys:
            assert f"`{key}`" in guide, f"{table}.{key}"
    for key in CONTINUUM_ARGS:
        assert f"`{key}`" in guide, f"continuum argument {key}"
    for name in builtin_scenes():
        assert f"`{name}`" in guide, name


def test_builtin_scene_models_default_auto_only_where_safe():
    """The default scene (the up-quench's contour hand-over) switches per cluster; every
    built-in polygon scene with an imposed shape runs pure polygons; the runner gives the
    contour's switcher keep_shaped=None (irregular clusters whose shapes are not the point)."""
    from sharpfront.hybrid import ModelSwitcher
    from sharpfront.runner import _model_options
    from sharpfront.scenefile import HYBRID_GENERATORS, simulation_model

    d = load_scene(None)
    assert d["model"]["kind"] == "auto" and d["initial"]["generator"] in HYBRID_GENERATORS
    assert simulation_model(d) == "auto"
    opts = _model_options(d, "polygons")
    assert opts["model"] == "auto" and isinstance(opts["switcher"], ModelSwitcher)
    assert opts["switcher"].keep_shaped is None
    for name in ("single_cluster", "hole_escape", "dissolving"):
        s = load_scene(name)
        assert simulation_model(s) == "polygons", name
        assert "switcher" not in _model_options(s, "polygons")
    # kind = "auto" on a shape-imposing generator: polygons
    assert simulation_model(validate_scene(minimal(model__kind="auto"))) == "polygons"
