"""The typed options model: one declaration per option (default, bounds, unit, help, flag), the CLI
generated from it, validation once with one clear line, and the core's import rules."""
import ast
import json
import math
import os
import pathlib

import pytest

from textart_addon.cli import main
from textart_addon.cli.flags import flag_table
from textart_addon.core.errors import InputError
from textart_addon.core.options import (ALL_OPTIONS, HatchOptions, TextOptions, BoundaryOptions,
                                        PageOptions)
from textart_addon.core.styles import STYLES, get_style, StyleResult

ROOT = pathlib.Path(__file__).resolve().parents[2]
CORE = ROOT / "textart_addon" / "core"


# ------------------------------------------------------------------------------- architecture
FORBIDDEN = ("bpy", "mathutils", "argparse", "gpu", "bmesh", "textart_addon.cli",
             "textart_addon.blender", "textart_addon.ui")


def _imports(path):
    """Every module an ``import`` / ``from ... import`` of ``path`` names (relative ones
    resolved against the file's package), anywhere in the file (functions included)."""
    rel = path.relative_to(ROOT).with_suffix("")
    pkg = list(rel.parts[:-1])              # the package the file is in
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg[:len(pkg) - (node.level - 1)] if node.level > 1 else pkg
                mod = ".".join(base + ([node.module] if node.module else []))
                out.append(mod)
                out += [f"{mod}.{a.name}" for a in node.names]
            else:
                out.append(node.module or "")
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) \
                in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
            out.append(str(node.args[0].value))
    return out


def test_core_never_imports_blender_cli_or_argparse():
    bad = []
    files = sorted(CORE.rglob("*.py"))
    assert len(files) > 30
    for f in files:
        for m in _imports(f):
            if any(m == x or m.startswith(x + ".") for x in FORBIDDEN):
                bad.append(f"{f.relative_to(ROOT)}: {m}")
    assert bad == []


def test_the_import_walker_sees_relative_and_function_level_imports(tmp_path):
    p = CORE / "styles" / "_probe_for_test.py"
    p.write_text("def f():\n    from ...blender import run\n    import argparse\n"
                 "    from .. import ui\n")
    try:
        got = _imports(p)
    finally:
        p.unlink()
    assert "textart_addon.blender" in got and "argparse" in got
    assert "textart_addon.core.ui" in got        # '..' from core/styles is core: not the ui layer


# ------------------------------------------------------------------------------- declarations
def test_every_option_has_help_a_default_and_consistent_bounds():
    n = 0
    for cls in ALL_OPTIONS + tuple(s.options for s in STYLES.values()):
        obj = cls()                                    # the defaults validate
        for name, spec in cls.specs().items():
            n += 1
            assert spec.help.strip() and len(spec.help) > 8, (cls.__name__, name)
            assert getattr(obj, name) == spec.default or spec.kind in ("factors",), (cls, name)
            if spec.lo is not None and spec.hi is not None:
                assert spec.lo < spec.hi
            for soft in (spec.soft_lo, spec.soft_hi):
                if soft is not None:
                    assert spec.lo is None or soft >= spec.lo
                    assert spec.hi is None or soft <= spec.hi
    assert n > 120


def test_flags_are_generated_from_the_model_with_todays_names():
    table = flag_table()
    want = {"--view", "--light", "--ortho", "--page", "--width", "--height", "--margin", "--zoom",
            "--zoom-center", "--resolution", "--visibility", "--shader", "--negative", "--seed",
            "--text", "--font", "--lines", "--density", "--outline", "--outline-width", "--svg",
            "--ps", "--png", "--dpi", "--stats", "--line-height", "--text-direction",
            "--text-flip", "--text-fill", "--text-dark", "--text-color", "--text-clip",
            "--min-width", "--max-width", "--no-repeat", "--hatch-dir", "--hatch-reverse",
            "--hatch-object-density", "--hatch-constant", "--hatch-noise", "--hatch-min-level",
            "--hatch-floor", "--hatch-tone-map", "--hatch-mode", "--hatch-width",
            "--hatch-max-width", "--hatch-wobble", "--hatch-output", "--hatch-taper",
            "--hatch-no-visibility", "--hatch-grazing-bias", "--hatch-point-light",
            "--hatch-specular", "--hatch-diffuse", "--shininess", "--silhouette-power"}
    assert want <= set(table)
    # a flag shared by two styles is one declaration (same default, bounds, help)
    owners = {c.__name__ for c, _ in table["--shader"][1]}
    assert {"TextOptions", "HatchOptions"} <= owners
    assert table["--hatch-min-level"][1] == [(HatchOptions, "min_level")]


def test_options_are_frozen_and_validated_once():
    o = HatchOptions(density=0.01)
    with pytest.raises(Exception):
        o.density = 0.02
    assert o.replace(noise=0.0).noise == 0.0 and o.noise == 0.3
    assert o["tolerance"] == 0.05
    assert TextOptions.from_kwargs(color=True).color_shading is True      # old name of the key
    assert HatchOptions.from_kwargs(color=(1, 0, 0)).line_color == (1.0, 0.0, 0.0)
    with pytest.raises(InputError, match="unknown hatching option"):
        HatchOptions.from_kwargs(bogus=1)
    assert isinstance(get_style("hatch").make_options(density=0.02), HatchOptions)


def test_registry_results_are_typed():
    from textart_addon.core.pipeline import build_scene
    sc = build_scene(model="sphere", page=(80, 80))
    r = get_style("boundary").render(sc, BoundaryOptions(zbuffer_resolution=200))
    assert isinstance(r, StyleResult) and r.stats["strokes"] == len(r.drawing) > 0
    with pytest.raises(InputError, match="takes BoundaryOptions"):
        get_style("boundary").render(sc, HatchOptions())


def test_resolved_defaults_keep_the_code_behaviour():
    # hatching max_width in width mode: the code's 1.1 xi L / 2 (the docstring said 2.2)
    assert "1.1·ξ·L/2" in HatchOptions.spec("max_width").help
    assert TextOptions().lines == 30                 # the CLI's default (the panel had 12)
    assert HatchOptions.spec("line_color").kind == "rgb" and TextOptions.spec("color_shading").kind == "bool"


# ------------------------------------------------------------------------------- issue 12 cases
def _cli(capsys, tmp_path, *args):
    rc = main([str(a) for a in args])
    err = capsys.readouterr().err.strip().splitlines()
    return rc, err


def _refused(capsys, tmp_path, style, *extra, needle, model="sphere"):
    out = tmp_path / "o.svg"
    rc, err = _cli(capsys, tmp_path, "--model", model, "--style", style, "--svg", out, *extra)
    assert rc == 2 and len(err) == 1 and err[0].startswith("textart: error: "), err
    assert needle in err[0], err
    assert not out.exists() and os.listdir(tmp_path) == []
    return err[0]


def test_seed_minus_one_hatch(capsys, tmp_path):
    _refused(capsys, tmp_path, "hatch", "--seed", "-1", needle="--seed must be zero or a positive integer")


def test_opt_density_is_the_density_option(capsys, tmp_path):
    rc, err = _cli(capsys, tmp_path, "--model", "sphere", "--style", "hatch", "--opt", "density=0.01",
                   "--stats", tmp_path / "s.json")
    assert rc == 0, err
    assert json.loads((tmp_path / "s.json").read_text())["density"] == 0.01


@pytest.mark.parametrize("item, needle", [
    ("shader=phong", "unknown shader 'phong'"),
    ("lines=x", "--lines must be an integer, got 'x'"),
    ("seed=-3", "--seed must be zero or a positive integer"),
    ("negative=maybe", "--negative must be true or false"),
    ("font=", "--font needs a file name"),
    ("text=", "the text is empty"),
    ("text", "--opt needs KEY=VALUE"),
])
def test_opt_keys_of_the_flags_are_typed_not_duplicated(capsys, tmp_path, item, needle):
    _refused(capsys, tmp_path, "text", "--opt", item, needle=needle)


def test_opt_text_and_shader_work(capsys, tmp_path):
    rc, err = _cli(capsys, tmp_path, "--model", "sphere", "--style", "text", "--opt", "text=hello world",
                   "--opt", "shader=specular", "--opt", "lines=6", "--opt", "negative=true",
                   "--stats", tmp_path / "s.json")
    assert rc == 0, err
    st = json.loads((tmp_path / "s.json").read_text())
    assert st["glyphs"] > 20 and st["lines"] == 6


def test_opt_max_curves_abc(capsys, tmp_path):
    _refused(capsys, tmp_path, "hatch", "--opt", "max_curves=abc",
             needle="--opt max_curves must be an integer, got 'abc'")


def test_opt_progress_is_not_an_option(capsys, tmp_path):
    _refused(capsys, tmp_path, "hatch", "--opt", "progress=1", needle="unknown hatching option: progress")


@pytest.mark.parametrize("flag", ["--hatch-noise", "--silhouette-power", "--hatch-wobble"])
def test_nan_is_refused(capsys, tmp_path, flag):
    _refused(capsys, tmp_path, "hatch", flag, "nan", needle=f"{flag} must be")


def test_hatch_min_level_negative(capsys, tmp_path):
    _refused(capsys, tmp_path, "hatch", "--hatch-min-level", "-1",
             needle="--hatch-min-level must be zero or a positive integer")


def test_hatch_min_level_1000_and_14_name_the_limit_to_raise(capsys, tmp_path):
    e = _refused(capsys, tmp_path, "hatch", "--hatch-min-level", "1000",
                 needle="--hatch-min-level 1000 is above the deepest level 18")
    assert "--opt max_level=N" in e
    e = _refused(capsys, tmp_path, "hatch", "--hatch-min-level", "14", model="teapot",
                 needle="--hatch-min-level 14 forces at least 524,")      # 32 patches x 2^14
    assert "--opt max_curves=N" in e


def test_shininess_negative(capsys, tmp_path):
    _refused(capsys, tmp_path, "hatch", "--shininess", "-5", needle="--shininess must be zero or a positive")


def test_hatch_width_zero(capsys, tmp_path):
    _refused(capsys, tmp_path, "hatch", "--hatch-width", "0", needle="--hatch-width must be a positive number")


def test_letter_spacing_huge(capsys, tmp_path):
    _refused(capsys, tmp_path, "text", "--opt", "letter_spacing=1e9",
             needle="--opt letter_spacing must be at most 10 em")


def test_stats_have_one_total(capsys, tmp_path):
    rc, err = _cli(capsys, tmp_path, "--model", "sphere", "--style", "text", "--lines", "6",
                   "--stats", tmp_path / "s.json")
    assert rc == 0, err
    st = json.loads((tmp_path / "s.json").read_text())
    assert "seconds_total" not in json.dumps(st)
    secs = st["seconds"]
    assert secs["total"] >= secs["render"] >= secs["render.total"] > 0


def test_python_api_gets_the_same_checks():
    from textart_addon.core.styles.hatch.render import render_hatch
    from textart_addon.core.pipeline import build_scene
    sc = build_scene(model="sphere", page=(80, 80))
    for bad in (dict(noise=math.nan), dict(min_level=-1), dict(shininess=-5), dict(line_width=0),
                dict(seed=-1), dict(gamma=math.inf), dict(density=1.5)):
        with pytest.raises(InputError):
            render_hatch(sc, **bad)


# ------------------------------------------------------------------------------- one place
def test_a_new_style_is_added_in_one_place(capsys, tmp_path):
    """A style registered once (its options class + entry point) runs from the CLI with its
    generated flag and --opt, its options validated by the model."""
    import sys
    import types
    from dataclasses import dataclass
    from textart_addon.core.options import Options, opt
    from textart_addon.core.styles import Style, register_style, STYLES, StyleResult
    from textart_addon.core.drawing import Drawing

    @dataclass(frozen=True)
    class DotOptions(Options):
        _label = "dots"
        n: int = opt(4, "dots per surface", lo=1, hi=100, flag="--dots-n")
        width: float = opt(0.5, "dot size", unit="mm", lo=0.0, lo_open=True, hi=10.0)

    def dot_style(scene, options, *, depth_map=None, progress=None):
        d = Drawing(scene.camera.page_size)
        for s in scene.surfaces:
            (u0, u1), (v0, v1) = s.domain
            for k in range(options.n):
                p = scene.camera.project(s.evaluate(u0 + (u1 - u0) * (k + 0.5) / options.n,
                                                    0.5 * (v0 + v1))[None])[0]
                d.add_polyline([p, p + options.width], width=options.width)
        return StyleResult(d, {"strokes": len(d)})

    mod = types.ModuleType("textart_test_dots")
    mod.dot_style = dot_style
    sys.modules[mod.__name__] = mod
    register_style(Style("dots", DotOptions, mod.__name__, "dot_style", "test dots"))
    try:
        rc, err = _cli(capsys, tmp_path, "--model", "sphere", "--style", "dots", "--dots-n", "7",
                       "--opt", "width=0.25", "--stats", tmp_path / "s.json")
        assert rc == 0, err
        assert json.loads((tmp_path / "s.json").read_text())["strokes"] == 7
        bad = tmp_path / "bad"
        bad.mkdir()
        _refused(capsys, bad, "dots", "--opt", "width=0", needle="--opt width must be a positive")
        _refused(capsys, bad, "dots", "--dots-n", "1000", needle="--dots-n must be at most 100")
    finally:
        STYLES.pop("dots")
        sys.modules.pop(mod.__name__)


def test_the_shared_depth_map_keeps_its_resolution_rule():
    """--outline / --save share one depth map: --opt zbuffer_resolution, else --resolution, else
    1200 -- not the text style's own default 500 (the pictures would change)."""
    from textart_addon.cli.command import build_parser, _shared_depth_resolution
    from textart_addon.cli.flags import flag_values
    ap = build_parser()

    def res(*a):
        args = ap.parse_args(["--model", "teapot", *a])
        return _shared_depth_resolution(args, PageOptions(**flag_values(args, PageOptions)), "text")
    assert res() == 1200
    assert res("--resolution", "800") == 800
    assert res("--resolution", "800", "--opt", "zbuffer_resolution=300") == 300


def test_options_init_and_frozen_guard_behave_as_dataclass_frozen():
    """The option classes' __init__ / __setattr__ / __delattr__ are Options' own (not compiled
    per class): the same arguments, errors and values as a dataclass(frozen=True) would give."""
    import dataclasses
    import pickle
    from textart_addon.core.options import HatchOptions, PageOptions
    from textart_addon.core.options.base import Options, opt

    @dataclasses.dataclass(frozen=True)            # the generated methods, for comparison
    class Ref(Options):
        a: float = opt(1.0, "a", lo=0.0)
        b: int = opt(2, "b", lo=0)

    from textart_addon.core.options.base import options_class

    @options_class
    class Mine(Options):
        a: float = opt(1.0, "a", lo=0.0)
        b: int = opt(2, "b", lo=0)

    for args, kw in [((), {}), ((3.0,), {}), ((3.0, 4), {}), ((), {"b": 5}), ((0.5,), {"b": 7})]:
        r, m = Ref(*args, **kw), Mine(*args, **kw)
        assert (r.a, r.b) == (m.a, m.b)
    for args, kw in [((1.0, 2, 3), {}), ((), {"c": 1}), ((1.0,), {"a": 2.0})]:
        with pytest.raises(TypeError) as er:
            Ref(*args, **kw)
        with pytest.raises(TypeError) as em:
            Mine(*args, **kw)
        assert str(em.value).replace("Mine", "Ref").split("(")[0] == str(er.value).split("(")[0]
        assert str(em.value).split(")", 1)[1] == str(er.value).split(")", 1)[1]
    with pytest.raises(InputError):
        Mine(a=-1.0)
    m = Mine(a=2.0)
    for f in (lambda: setattr(m, "a", 3.0), lambda: delattr(m, "a"), lambda: setattr(m, "z", 1)):
        with pytest.raises(dataclasses.FrozenInstanceError):
            f()
    assert m.a == 2.0 and dataclasses.replace(m, b=9).b == 9 and m.replace(a=4.0).a == 4.0
    h = HatchOptions(density=0.002, line_width=0.5)
    assert pickle.loads(pickle.dumps(h)) == h and hash(h) == hash(HatchOptions(density=0.002, line_width=0.5))
    assert PageOptions() == PageOptions() and dataclasses.is_dataclass(h)
    with pytest.raises(dataclasses.FrozenInstanceError):
        h.density = 1.0
