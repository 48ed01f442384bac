import numpy as np
import pytest

from textart_addon.core import pipeline
from textart_addon.cli import command as cli_main
from textart_addon.core.errors import InputError, OutputError
from textart_addon.core.drawing import Drawing


def test_build_scene_defaults_and_auto_page():
    sc = pipeline.build_scene(model="teapot")
    assert sc.page_size == (297.0, 210.0)           # wide teapot -> landscape
    assert len(sc.surfaces) == 32 and len(sc.names) == 32
    np.testing.assert_allclose(sc.lights[0].direction,
                               np.array(pipeline.DEFAULT_LIGHT) / np.linalg.norm(pipeline.DEFAULT_LIGHT))
    sc = pipeline.build_scene(model="sphere", page="A4", view=(0, 0, 1), ortho=True)
    assert sc.page_size == (210.0, 297.0) and sc.camera.is_ortho
    with pytest.raises(InputError):
        pipeline.build_scene(model="sphere", width=100)
    with pytest.raises(InputError):
        pipeline.build_scene()


def test_parse_opts_uses_declared_types():
    o = cli_main.parse_opts(["iso=3", "line-width=0.5", "zbuffer_resolution=400"], "boundary")
    assert o == {"iso": 3, "line_width": 0.5, "zbuffer_resolution": 400}
    assert isinstance(o["iso"], int) and isinstance(o["line_width"], float)
    with pytest.raises(InputError, match="unknown boundary option"):     # typed by the model now
        cli_main.parse_opts(["foo=[1, 2]"], "boundary")
    with pytest.raises(InputError):
        cli_main.parse_opts(["iso=x"], "boundary")
    with pytest.raises(InputError):
        cli_main.parse_opts(["novalue"], "boundary")


def test_boundary_sphere_hides_the_back():
    sc = pipeline.build_scene(model="sphere", view=(0, -1, 0), ortho=True, page=(100, 100))
    d, st = pipeline.render(sc, "boundary", zbuffer_resolution=300)
    assert st["strokes"] == len(d) > 0
    P = np.concatenate([s.points3d for s in d.strokes])
    assert np.all(P[:, 1] < 0.05)                   # only the front half (y < 0) is drawn


def test_write_outputs_all_or_nothing(tmp_path):
    d = Drawing((50, 50))
    d.add_polyline([[1, 1], [20, 30]])
    t = pipeline.write_outputs(d, svg=tmp_path / "a.svg", ps=tmp_path / "a.ps",
                               stats=tmp_path / "s.json", stats_data={"strokes": np.int64(1)})
    assert t >= 0 and sorted(p.name for p in tmp_path.iterdir()) == ["a.ps", "a.svg", "s.json"]
    bad = Drawing((50, 50))
    bad.add_polyline([[1, 1], [np.nan, 3]])
    with pytest.raises(OutputError):
        pipeline.write_outputs(bad, svg=tmp_path / "b.svg", ps=tmp_path / "b.ps")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.ps", "a.svg", "s.json"]


def test_degenerate_surfaces_give_clear_errors_and_are_skipped_among_good_ones():
    import numpy as np
    from textart_addon.core import NurbsSurface, models
    from textart_addon.core.errors import LayoutError, RenderError
    from textart_addon.core.pipeline import build_scene
    from textart_addon.core.styles.text.render import render_text
    from textart_addon.core.styles.hatch.render import render_hatch
    k = [0, 0, 0, 0, 1, 1, 1, 1]
    point = NurbsSurface(np.zeros((4, 4, 3)) + [0, 0, 1.0], k, k, 3, 3, name="point")
    u = np.linspace(0, 1, 4)[:, None].repeat(4, 1)
    curve = NurbsSurface(np.stack([u, np.zeros((4, 4)), np.ones((4, 4))], -1), k, k, 3, 3, name="curve")
    with pytest.raises(RenderError, match="no extent"):
        build_scene(surfaces=[point])
    with pytest.raises(LayoutError, match="no surface has any height"):
        render_text(build_scene(surfaces=[curve]))
    sc = build_scene(surfaces=models.load("sphere") + [point, curve])
    d, st = render_text(sc)
    assert st["glyphs"] > 100 and {s.source for s in d.strokes} <= set(sc.names)
    d, st = render_hatch(sc)
    assert st["curves"] > 10
