"""Blender SURFACE splines -> core NurbsSurface must evaluate to Blender's own tessellation.

For every order (2-4 x 2-4) and every endpoint / Bézier / cyclic flag in both directions, on nets
of 4x4, 6x6 and 7x7 points with random positions and weights, the core surface sampled at Blender's
parameters equals ``to_mesh()`` vertices to 1e-4 of the surface size; the combinations Blender
draws as nothing are exactly the ones reported as skipped.
"""
import itertools

import numpy as np
import pytest

ORDERS = (2, 3, 4)
FLAGS = list(itertools.product((False, True), repeat=3))      # endpoint, bezier, cyclic
RES_U, RES_V = 3, 2


def _net(bpy, subdivide=0, drop_row_col=False):
    bpy.ops.surface.primitive_nurbs_surface_surface_add()
    o = bpy.context.active_object
    if subdivide:
        bpy.ops.object.mode_set(mode='EDIT')
        bpy.ops.curve.select_all(action='SELECT')
        for _ in range(subdivide):
            bpy.ops.curve.subdivide()
        bpy.ops.object.mode_set(mode='OBJECT')
    if drop_row_col:
        for pick in (lambda k, pu: k // pu == 3, lambda k, pu: k % pu == 3):
            s = o.data.splines[0]
            for k, p in enumerate(s.points):
                p.select = pick(k, s.point_count_u)
            bpy.ops.object.mode_set(mode='EDIT')
            bpy.ops.curve.delete(type='VERT')
            bpy.ops.object.mode_set(mode='OBJECT')
    return o


def _mesh_verts(obj, dg):
    ev = obj.evaluated_get(dg)
    me = ev.to_mesh()
    V = np.empty(len(me.vertices) * 3)
    me.vertices.foreach_get("co", V)
    ev.to_mesh_clear()
    return V.reshape(-1, 3)


@pytest.fixture(scope="module")
def sweep():
    import bpy
    from textart_addon.blender import convert
    bpy.ops.wm.read_factory_settings(use_empty=True)
    nets = [_net(bpy), _net(bpy, 1, drop_row_col=True), _net(bpy, 1)]
    rng = np.random.default_rng(7)
    dg = bpy.context.evaluated_depsgraph_get()
    rows = []
    for o in nets:
        o.location = (0.5, -1.0, 2.0)
        o.rotation_euler = (0.3, 0.2, 1.1)
        s = o.data.splines[0]
        co = np.empty(len(s.points) * 4, np.float32)
        s.points.foreach_get("co", co)
        co = co.reshape(-1, 4)
        co[:, :3] += rng.normal(scale=0.3, size=(len(co), 3))
        co[:, 3] = rng.uniform(0.3, 3.0, len(co))
        s.points.foreach_set("co", co.ravel())
        s.resolution_u, s.resolution_v = RES_U, RES_V
        pu, pv = s.point_count_u, s.point_count_v
        dg.update()
        M = np.array(o.matrix_world)
        for ou, ov in itertools.product(ORDERS, ORDERS):
            for fu in FLAGS:
                for fv in FLAGS:
                    s.order_u, s.order_v = ou, ov
                    s.use_endpoint_u, s.use_bezier_u, s.use_cyclic_u = fu
                    s.use_endpoint_v, s.use_bezier_v, s.use_cyclic_v = fv
                    o.data.update_tag()
                    dg.update()
                    V = _mesh_verts(o, dg)
                    V = V @ M[:3, :3].T + M[:3, 3]          # world space
                    report = []
                    surfs = convert.surfaces_from_object(o, report=report)
                    row = dict(net=(pu, pv), orders=(ou, ov), fu=fu, fv=fv, blender=len(V),
                               ours=len(surfs), report=report, err=None)
                    if surfs and len(V):
                        tu = convert.blender_sample_params(pu, ou, RES_U, *fu)
                        tv = convert.blender_sample_params(pv, ov, RES_V, *fv)
                        P = surfs[0].evaluate(tu[:, None], tv[None, :]).reshape(-1, 3)
                        if P.shape == V.shape:
                            row["err"] = float(np.abs(P - V).max() / np.ptp(V, axis=0).max())
                        else:
                            row["err"] = np.inf
                    rows.append(row)
    return rows


def test_every_flag_combination_matches_blender(sweep):
    valid = [r for r in sweep if r["blender"]]
    assert len(valid) > 1000                     # most combinations are drawable
    errs = np.array([r["err"] if r["err"] is not None else np.inf for r in valid])
    worst = valid[int(np.argmax(errs))]
    assert errs.max() <= 1e-4, worst
    # every (order_u, order_v) x flags combination is checked on at least one net
    covered = {(r["orders"], r["fu"], r["fv"]) for r in valid}
    assert len(covered) == len(ORDERS) ** 2 * len(FLAGS) ** 2


def test_empty_cases_are_reported_not_crashed(sweep):
    empty = [r for r in sweep if not r["blender"]]
    assert len(empty) > 100
    for r in empty:
        assert r["ours"] == 0, r
        assert len(r["report"]) == 1 and "draws nothing" in r["report"][0][1], r
    # and nothing Blender draws is dropped by us
    assert all(r["ours"] == 1 for r in sweep if r["blender"])


def test_knots_match_blender_examples():
    from textart_addon.blender.convert import blender_knots, blender_param_range
    assert blender_knots(4, 4).tolist() == list(range(8))
    assert blender_knots(4, 4, endpoint=True).tolist() == [0, 0, 0, 0, 1, 1, 1, 1]
    assert blender_knots(7, 4, bezier=True).tolist() == [0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3]
    # cyclic: order-1 extra knots for the wrapped basis functions
    k = blender_knots(5, 3, cyclic=True)
    assert len(k) == 5 + 3 + 2 and blender_param_range(5, 3, cyclic=True) == (2.0, 7.0)


def test_non_surface_objects_and_curve_splines(blank):
    import bpy
    from textart_addon.core.errors import InputError
    from textart_addon.blender import convert
    bpy.ops.mesh.primitive_cube_add()
    cube = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_curve_add()       # a 4x1 "surface": Blender draws a curve
    curve = bpy.context.active_object
    bpy.ops.surface.primitive_nurbs_surface_sphere_add()
    sphere = bpy.context.active_object
    with pytest.raises(InputError):
        convert.surfaces_from_object(cube)
    report = []
    surfs, names, sources = convert.surfaces_from_objects([cube, curve, sphere], report=report)
    # the cube is a MESH with a UV map: drawn on its UV islands beside the NURBS sphere
    assert set(sources) == {cube.name, sphere.name} and sources.count(sphere.name) == 1
    assert all(getattr(s, "kind", "") == "mesh" for s, o in zip(surfs, sources) if o == cube.name)
    assert "at least 2 points in v" in " ".join(r for n, r in report if n.startswith(curve.name))
    cube.data.uv_layers.remove(cube.data.uv_layers[0])        # without a UV map: reported
    cube.data.update()
    report = []
    surfs, names, sources = convert.surfaces_from_objects([cube, curve, sphere], report=report)
    assert sources == [sphere.name] and len(surfs) == 1
    assert "no UV map" in dict(report)[cube.name]
    # the sphere is an exact rational surface of radius 1 around its origin
    S = surfs[0]
    (u0, u1), (v0, v1) = S.domain
    u, v = np.meshgrid(np.linspace(u0, u1, 9), np.linspace(v0, v1, 13))
    r = np.linalg.norm(S.evaluate(u, v) - np.array(sphere.location), axis=-1)
    assert np.abs(r - 1.0).max() < 1e-5


def test_nan_control_point_is_reported_and_skipped_not_fatal(blank):
    import bpy
    from textart_addon.blender import convert
    bpy.ops.surface.primitive_nurbs_surface_sphere_add()
    bad = bpy.context.active_object
    bad.data.splines[0].points[3].co = (float("nan"), 0.0, 0.0, 1.0)
    bpy.ops.surface.primitive_nurbs_surface_torus_add(location=(3, 0, 0))
    good = bpy.context.active_object
    report = []
    surfs, names, sources = convert.surfaces_from_objects([bad, good], report=report)
    assert sources == [good.name]
    msgs = " ".join(r for n, r in report if n.startswith(bad.name))
    assert "NaN" in msgs and "skipped" in msgs
    # the user's object is untouched (still NaN, not "repaired")
    assert np.isnan(bad.data.splines[0].points[3].co[0])
