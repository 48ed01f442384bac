"""The panel's properties (scene.textart) against the typed options model: every property has a
description; every property that is an engine option has its field's default, hard and soft
limits (except the few of ``properties.DIFFERS``, which say why) and is reachable from the CLI
with the same default; the panel's options object validates like the CLI's."""
import math

import pytest

from textart_addon.cli.flags import flag_table
from textart_addon.core.errors import InputError


@pytest.fixture
def settings(bpy_mod):
    import textart_addon
    if not hasattr(bpy_mod.types.Scene, "textart"):
        textart_addon.register()
    bpy_mod.ops.wm.read_factory_settings(use_empty=True)
    return bpy_mod.context.scene.textart


def _close(a, b):
    return math.isclose(float(a), float(b), rel_tol=1e-6, abs_tol=1e-7)


def test_every_property_has_a_description(settings):
    props = [p for p in settings.bl_rna.properties if p.identifier != "rna_type"]
    assert len(props) >= 42
    assert [p.identifier for p in props if len(p.description.strip()) < 8] == []


def test_panel_properties_match_their_option_fields(settings, bpy_mod):
    from textart_addon.ui import properties as P
    rna = settings.bl_rna.properties
    assert len(P.MODEL_FIELDS) >= 25
    assert set(P.DIFFERS) <= set(P.MODEL_FIELDS)
    flags = {spec.flag: spec for spec, _ in flag_table().values()}
    checked = 0
    for prop, (cls, field) in P.MODEL_FIELDS.items():
        spec = cls.spec(field)
        p = rna[prop]
        assert spec.help.split()[0].lower() in p.description.lower() or prop in P.DIFFERS, prop
        if spec.flag:                               # reachable from the CLI, same declaration
            assert flags[spec.flag] == spec
        if prop in P.DIFFERS:
            continue
        checked += 1
        if isinstance(p, bpy_mod.types.EnumProperty):
            assert p.default.lower() == spec.default, prop
            assert {i.identifier.lower() for i in p.enum_items} <= set(spec.choices), prop
            continue
        if isinstance(p, bpy_mod.types.BoolProperty):
            assert p.default == spec.default, prop
            continue
        if isinstance(p, bpy_mod.types.StringProperty):      # plotter device / profile names
            assert p.default == spec.default, prop
            continue
        if p.is_array:
            assert all(_close(a, b) for a, b in zip(p.default_array, spec.default)), prop
        else:
            assert _close(p.default, spec.default), (prop, p.default, spec.default)
        for lim, rna_hard, rna_soft in ((spec.lo, p.hard_min, p.soft_min),
                                        (spec.hi, p.hard_max, p.soft_max)):
            if lim is not None:
                assert _close(rna_hard, min(lim, 2 ** 31 - 1)), (prop, lim, rna_hard)
        if spec.soft_lo is not None:
            assert _close(p.soft_min, spec.soft_lo), prop
        if spec.soft_hi is not None:
            assert _close(p.soft_max, spec.soft_hi), prop
    assert checked >= 20


def test_panel_options_are_validated_by_the_model(settings):
    from textart_addon.ui.properties import render_options
    from textart_addon.core.options import TextOptions, HatchOptions
    o = render_options(settings)
    assert isinstance(o, TextOptions) and o.lines == 30 and o.points3d
    settings.style = 'HATCH'
    settings.cross_hatch = True
    settings.color = (1.0, 0.0, 0.0)
    o = render_options(settings)
    assert isinstance(o, HatchOptions) and o.direction == "uv" and o.line_color == (1.0, 0.0, 0.0)
    settings.density = 0.0                          # the panel allows 0, the model refuses it
    with pytest.raises(InputError, match="--density must be a positive number"):
        render_options(settings)
