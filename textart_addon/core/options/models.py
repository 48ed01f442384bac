"""The options of TextArt, one frozen dataclass per concern (see :mod:`.base` for ``opt``).

* :class:`ShadingOptions` — shader, negative tones, the shader coefficients (both styles);
* :class:`TextOptions` — the text style (paper 000);
* :class:`HatchOptions` — the hatching style (paper 001);
* :class:`BoundaryOptions` — the boundary style;
* :class:`OutlineOptions` — the ``--outline`` overlay;
* :class:`ShadowOptions` — cast shadows (``core/scene/shadow.py``), both styles;
* :class:`PageOptions` — page, camera, visibility (the scene the styles draw);
* :class:`OutputOptions` — the files written.

Every field has its default, hard bounds (``lo``/``hi``; refused outside), soft bounds (UI
hints), unit, one-line help and, when it has one, its batch-CLI flag.  The batch CLI generates
its flags from these declarations and the Blender panel's properties are generated from / checked
against them (``ui/properties.py``, ``tests/blender``).

Resolved inconsistencies of the older option tables (kept behaviour, one meaning per name):

* ``color`` meant "colour shading on/off" for text and "the line RGB" for hatching: the fields are
  now ``TextOptions.color_shading`` (bool) and ``HatchOptions.line_color`` /
  ``BoundaryOptions.line_color`` (RGB); ``color=`` is still accepted by ``from_kwargs`` as an old
  alias of each.
* hatching ``max_width`` (width mode): the code's default 1.1·ξ·L/2 is kept (the docstring said
  2.2·ξ·L/2); pictures do not change.
* text ``lines``: the CLI's default 30 (the Blender panel had 12).
"""
from __future__ import annotations

from ..errors import InputError
from ..scene.camera import MIN_PAGE_MM, MAX_PAGE_MM
from ..scene.shading import SHADERS
from ..scene.visibility import MAX_RESOLUTION
from .base import Options, options_class, opt

__all__ = ["ShadingOptions", "TextOptions", "HatchOptions", "BoundaryOptions", "OutlineOptions",
           "ShadowOptions", "PageOptions", "OutputOptions", "MeshOptions", "HATCH_SHADERS", "MAX_ISO_CURVES",
           "UV_PROJECTIONS", "MAX_MESH_TRIANGLES"]

HATCH_SHADERS = SHADERS + ("point",)
UV_PROJECTIONS = ("smart", "cube", "sphere", "cylinder")
MAX_MESH_TRIANGLES = 4_000_000    # core/geometry/mesh.MAX_TRIANGLES
MAX_ISO_CURVES = 200_000          # default work limit of hatching (raise with --opt max_curves=N)


def _zbuffer(default):
    return opt(default, "core z-buffer resolution (pixels of the larger page side)", unit="px",
               lo=2, hi=MAX_RESOLUTION, soft_lo=100, soft_hi=4000)


def _seed():
    return opt(0, "random seed (noise, wobble)", lo=0, hi=2 ** 31 - 1, flag="--seed")


# ---------------------------------------------------------------------------- shading
@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class ShadingOptions(Options):
    """The shader and its coefficients (``core/scene/shading.ShadingParams``), both styles."""
    _label = "shading"
    shader: object = opt("cosine", "illumination model: cosine | diffuse | specular | silhouette | "
                         "distance; point (hatching: distance^4 point light, with "
                         "--hatch-point-light); or a Python callable", kind="shader",
                         choices=HATCH_SHADERS, flag="--shader")
    negative: bool = opt(False, "negative tones (wide outlines / dense lines where lit)",
                         flag="--negative", cli={"action": "store_true"})
    ambient: float = opt(0.05, "ambient term I_a of the shaders", lo=0.0, hi=1.0)
    diffuse: float = opt(0.95, "diffuse term (paper 001's α of Eqs. 1-2)", lo=0.0, hi=2.0,
                         flag="--hatch-diffuse")
    specular: float = opt(0.0, "specular term (paper 001's β of Eq. 2; the specular shader uses "
                          "0.5 when it is 0)", lo=0.0, hi=2.0, flag="--hatch-specular")
    shininess: float = opt(20.0, "specular power (α of Eq. 4.6, c of Eq. 2)", lo=0.0, hi=10000.0,
                           soft_lo=0.1, soft_hi=500.0, flag="--shininess")
    bias: float = opt(1.0, "exponent ω applied to the shade", lo=0.0, lo_open=True, hi=100.0,
                      soft_lo=0.01, soft_hi=20.0)
    gamma: float = opt(2.0, "power of the silhouette / distance shaders (γ of Eqs. 4.8-4.9, c of "
                       "Eq. 4)", lo=0.0, lo_open=True, hi=100.0, soft_lo=0.01, soft_hi=20.0,
                       flag="--silhouette-power")
    distance_ref: float = opt(None, "distance shader: reference distance (world units; default: "
                              "the nearest surface point)", kind="float", lo=0.0, lo_open=True)
    shadows: object = opt(None, "cast-shadow maps (core.scene.shadow.cast_shadows; set by the CLI's "
                          "--shadows and the Blender layer)", kind="object")

    def params(self, base=None):
        """The :class:`~textart_addon.core.scene.shading.ShadingParams` of these coefficients
        (starting from ``base``; fields left at their defaults keep ``base``'s values)."""
        from ..scene.shading import ShadingParams
        changed = {}
        for name in ("ambient", "diffuse", "specular", "shininess", "bias", "gamma", "distance_ref",
                     "shadows"):
            v = getattr(self, name)
            if base is None or v != self.spec(name).default:
                changed[name] = v
        return (base or ShadingParams()).with_(**changed)


# ---------------------------------------------------------------------------- text
@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class TextOptions(ShadingOptions):
    """Half-toned text (paper 000): :func:`textart_addon.core.styles.text.render.text_style`."""
    _label = "text"
    _aliases = {"color": "color_shading", "params": "shading"}
    seed: int = _seed()
    text: str = opt(None, "the text to lay out (default: Shakespeare's sonnet 130, repeated)",
                    kind="str", flag="--text")
    font: object = opt(None, "font file (TTF/OTF/WOFF/WOFF2/Type 1) or a Font (default: the "
                       "bundled DejaVu Serif)", kind="file", flag="--font",
                       cli={"metavar": "FILE", "type": str})
    lines: int = opt(30, "lines of text on the tallest surface", lo=1, hi=100_000, soft_hi=200,
                     flag="--lines", none=True)
    line_height: float = opt(None, "world height of one line of text (overrides --lines)",
                             kind="float", unit="world", lo=0.0, lo_open=True, flag="--line-height")
    direction: str = opt("auto", "text direction on every surface: u, v or auto (more horizontal "
                         "on the page)", choices=("auto", "u", "v"), flag="--text-direction")
    orient: str = opt("auto", "auto: flip/mirror each surface so text reads upright and "
                      "unmirrored; none", choices=("auto", "none"))
    flip: bool = opt(False, "rotate the text by 180 degrees on every surface (after orient)",
                     flag="--text-flip", cli={"action": "store_true"})
    mirror: bool = opt(False, "mirror the text on every surface (after orient)")
    margin: float = opt(0.25, "left/right margin of every line, in line heights", unit="lines",
                        lo=0.0, hi=100.0, soft_hi=2.0)
    letter_spacing: float = opt(0.0, "extra space after each glyph, in em", unit="em", lo=-1.0,
                                hi=10.0, soft_lo=-0.5, soft_hi=2.0)
    word_spacing: float = opt(1.0, "multiplier of the font's space width", lo=0.0, hi=100.0,
                              soft_hi=5.0)
    max_word_gap: float = opt(3.0, "widest inter-word gap of a justified line, in spaces (wider: "
                              "the line keeps normal spaces and is centred)", unit="spaces",
                              lo=1.0, hi=1000.0, soft_hi=10.0)
    align: str = opt("justify", "justify (up to max_word_gap), left or center (ragged)",
                     choices=("justify", "left", "center"))
    max_glyphs: int = opt(3_000_000, "refuse layouts estimated to place more glyph slots than "
                          "this", lo=1, raise_hint="raise it with --opt max_glyphs=N")
    repeat: bool = opt(True, "repeat the text to fill every line (false: spread it once by "
                       "Eq. 4.2)", flag="--no-repeat",
                       cli={"action": "store_false", "help": "lay the text out once (Eq. 4.2) "
                            "instead of repeating it to fill every line"})
    min_width: float = opt(None, "outline width of the lightest tone (default: 0.6% of the line "
                           "height on the page)", kind="float", unit="mm", lo=0.0, hi=1000.0,
                           flag="--min-width")
    max_width: float = opt(None, "outline width of the darkest tone (default: 7% of the line "
                           "height on the page)", kind="float", unit="mm", lo=0.0, hi=1000.0,
                           flag="--max-width")
    tolerance: float = opt(0.01, "cubic approximation tolerance on the page", unit="mm", lo=0.0,
                           lo_open=True, hi=100.0, soft_lo=0.001, soft_hi=1.0)
    output_curves: str = opt("cubic", "cubic or polyline output", choices=("cubic", "polyline"))
    fill: bool = opt(False, "filled text: solid glyphs whose ink area follows the tone",
                     flag="--text-fill", cli={"action": "store_true"})
    fill_rule: str = opt("area", "filled text: area (outline width solved from each glyph's page "
                         "area and perimeter) or threshold (embolden above 0.35 ink, erode below)",
                         choices=("area", "threshold"))
    fill_bold_max: float = opt(0.4, "filled text: widest emboldening outline, in page line "
                               "heights", lo=0.0, hi=10.0)
    fill_erode_max: float = opt(0.8, "filled text: deepest erosion, as a fraction of the glyph's "
                                "mean stem width (1 would erase it)", lo=0.0, hi=1.0)
    dark: bool = opt(False, "light text on a dark background (Fig. 11)", flag="--text-dark",
                     cli={"action": "store_true"})
    color_shading: bool = opt(False, "colour shading (Fig. 10: blue material, red specular)",
                              flag="--text-color", cli={"action": "store_true"})
    color_floor: float = opt(0.35, "colour mode: thinnest outline as a fraction of max_width (lit "
                             "colours stay visible)", lo=0.0, hi=1.0)
    clip_partial: bool = opt(False, "draw the visible parts of symbols that cross the visibility "
                             "boundary", flag="--text-clip", cli={"action": "store_true"})
    points3d: bool = opt(False, "give every stroke its world control points on the surface (the "
                         "Blender layer sets this)")
    zoom: float = opt(1.0, "close-up (Fig. 12): magnify the picture by this factor about "
                      "zoom_center (exact page-space crop of the camera)", lo=0.0, lo_open=True,
                      hi=1e6)
    zoom_center: tuple = opt(None, "page point (x_mm, y_mm) of the un-zoomed picture that becomes "
                             "the page centre (default: the page centre)", kind="vec2", unit="mm")
    merge: bool = opt(True, "join surfaces that share a whole boundary into bigger surfaces, "
                      "exactly, so the lines of text run across the seams")
    merge_tol: float = opt(1e-9, "merge: boundary control points must agree within this fraction "
                           "of the patches' size", lo=0.0, hi=1.0)
    zbuffer_resolution: int = _zbuffer(500)
    light_distance: float = opt(1.5, "distance shader with only directional lights: point light "
                                "this many model sizes from the centre, toward the light",
                                lo=0.0, lo_open=True, hi=1e6)
    shading: object = opt(None, "a ShadingParams to start from (Python API)", kind="object")
    frame_layout: str = opt("first", "animation frames: first = line height and text placement "
                            "of the first frame for the whole range (text sticks to moving, "
                            "deforming surfaces); per-frame = only the line height is kept",
                            choices=("first", "per-frame"), flag="--frame-layout")
    pinned_layout: object = opt(None, "a pinned text layout (core.styles.text.pinned."
                                "PinnedLayout or its bytes): its glyphs are re-composed onto "
                                "these surfaces instead of laying the text out anew",
                                kind="object")
    two_sided: bool = opt(None, "light both sides of the surfaces (default: the shader's, true)",
                          kind="bool")
    ambient_color: tuple = opt(None, "colour mode: ambient material colour (RGB 0-1)", kind="rgb",
                               lo=0.0, hi=1.0)
    diffuse_color: tuple = opt(None, "colour mode: diffuse material colour (RGB 0-1)", kind="rgb",
                               lo=0.0, hi=1.0)
    specular_color: tuple = opt(None, "colour mode: specular colour (RGB 0-1)", kind="rgb",
                                lo=0.0, hi=1.0)

    def check(self):
        if isinstance(self.shader, str) and self.shader not in SHADERS:
            raise InputError(f"unknown shader {self.shader!r} for text; choose one of "
                             f"{', '.join(SHADERS)} (or pass a callable).")
        if (self.min_width is not None and self.max_width is not None
                and self.min_width > self.max_width):
            raise InputError(f"widths must satisfy 0 <= min_width <= max_width (--min-width, "
                             f"--max-width), got {self.min_width:g}, {self.max_width:g}.")

    def shading_params(self):
        """ShadingParams of these options (``shading`` as the base, then the coefficients)."""
        p = self.params(self.shading)
        extra = {k: getattr(self, k) for k in ("two_sided", "ambient_color", "diffuse_color",
                                                "specular_color") if getattr(self, k) is not None}
        return p.with_(**extra) if extra else p


# ---------------------------------------------------------------------------- hatching
@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class HatchOptions(ShadingOptions):
    """Adaptive isoparametric hatching (paper 001):
    :func:`textart_addon.core.styles.hatch.render.hatch_style`."""
    _label = "hatching"
    _aliases = {"color": "line_color"}
    seed: int = _seed()
    density: float = opt(0.004, "the paper's ξ: in the darkest tone neighbouring lines are at "
                         "most 2ξ of the picture's larger side apart (smaller: denser)",
                         unit="of the picture", lo=0.0, hi=1.0, lo_open=True, hi_open=True,
                         soft_lo=0.0005, soft_hi=0.5, flag="--density")
    direction: str = opt("u", "hatch along iso-u, iso-v or both (cross-hatching, Fig. 12)",
                         choices=("u", "v", "uv"), flag="--hatch-dir")
    reverse: tuple = opt((), "swap the hatching direction of these objects (names, fnmatch "
                         "patterns or indices; Fig. 11)", kind="names", flag="--hatch-reverse",
                         cli={"action": "append", "metavar": "NAME"})
    object_density: dict = opt(None, "multiply ξ for objects matching NAME (Fig. 11)",
                               kind="factors", flag="--hatch-object-density",
                               cli={"action": "append", "metavar": "NAME=FACTOR"})
    constant: bool = opt(False, "constant tolerance δ ≡ 1 (Definition 1 / Fig. 1)",
                         flag="--hatch-constant", cli={"action": "store_true"})
    tone_map: str = opt("inverse", "tone to spacing: inverse (ink density ∝ tone) or linear "
                        "(Eq. 1's δ ∝ s)", choices=("inverse", "linear"), flag="--hatch-tone-map")
    floor: float = opt(0.12, "lightest tone kept (sparsest lines 1/floor apart)", lo=0.0,
                       lo_open=True, hi=1.0, flag="--hatch-floor")
    noise: float = opt(0.3, "white noise on δ̂'s coefficients (Fig. 6; 0 gives Fig. 5)", lo=0.0,
                       hi=1.0, flag="--hatch-noise")
    min_level: int = opt(1, "forced subdivision levels of Algorithm 1 (each level doubles the "
                         "curves; at most max_level)", lo=0, soft_hi=12, flag="--hatch-min-level")
    max_level: int = opt(18, "deepest subdivision level of Algorithm 1", lo=0, hi=30)
    max_gap: float = opt(None, "pairs farther apart than this fraction of the larger page side "
                         "are always split (default max(0.1, ξ/floor))", kind="float", lo=0.0,
                         lo_open=True, hi=10.0)
    mode: str = opt("density", "density (tone by spacing, Figs. 1-13) or width (uniform spacing, "
                    "width follows the tone, Fig. 14)", choices=("density", "width"),
                    flag="--hatch-mode")
    line_width: float = opt(0.25, "hatch line width (density mode)", unit="mm", lo=0.0,
                            lo_open=True, hi=100.0, soft_lo=0.001, soft_hi=5.0, flag="--hatch-width")
    max_width: float = opt(None, "width mode: darkest line width (default 1.1·ξ·L/2, L the "
                           "larger page side)", kind="float", unit="mm", lo=0.0, lo_open=True,
                           hi=1000.0, flag="--hatch-max-width")
    width_noise: float = opt(0.25, "width mode: relative noise on the widths", lo=0.0, hi=1.0)
    wobble: float = opt(0.0, "hand-drawn wobble amplitude (Section V)", unit="mm", lo=0.0,
                        hi=100.0, flag="--hatch-wobble")
    wobble_length: float = opt(6.0, "wavelength of the wobble", unit="mm", lo=0.0, lo_open=True,
                               hi=1e4)
    output: str = opt("polyline", "output curves: polyline or cubic (both within tolerance of the "
                      "exact visible iso-curves)", choices=("polyline", "cubic"),
                      flag="--hatch-output")
    tolerance: float = opt(0.05, "approximation tolerance of the output curves on the page",
                           unit="mm", lo=0.0, lo_open=True, hi=100.0)
    visibility: bool = opt(True, "hidden-line removal (false: draw hidden curves too)",
                           flag="--hatch-no-visibility",
                           cli={"action": "store_false", "help": "draw the hidden curves too (no "
                                "hidden-line removal)"})
    zbuffer_resolution: int = _zbuffer(1200)
    seg_len: float = opt(0.1, "iso-curve segment length for orientation, fraction of the larger "
                         "page side", lo=0.0, lo_open=True, hi=10.0)
    vis_step: float = opt(0.8, "visibility sampling step along the curves", unit="mm", lo=0.0,
                          lo_open=True, hi=100.0)
    field: object = opt(None, "callable(points (N,3)) -> intensity (N,): a trivariate shader "
                        "δ(x, y, z) (Python API)", kind="object")
    line_color: tuple = opt((0.0, 0.0, 0.0), "line colour (RGB 0-1)", kind="rgb", lo=0.0, hi=1.0)
    layer: str = opt("hatch", "drawing layer of the strokes")
    point_gamma: float = opt(4.0, "point shader: intensity (d_ref / d)^point_gamma (Fig. 13)",
                             lo=0.0, hi=100.0)
    point_light: tuple = opt(None, "point light position (world) for --shader point",
                             kind="vec3", flag="--hatch-point-light",
                             cli={"nargs": 3, "metavar": ("X", "Y", "Z")})
    grazing_bias: float = opt(0.5, "slope bias (pixels x tan θ) closing gaps of curves at "
                              "grazing angles (0: the plain depth test)", unit="px", lo=0.0,
                              hi=100.0, flag="--hatch-grazing-bias")
    grazing_max_tan: float = opt(20.0, "largest tan θ of the grazing bias", lo=0.0, hi=1e6)
    grazing_cos: float = opt(0.1, "visible stretches seeing only background with |n·v| below "
                             "this are dropped (0: keep)", lo=0.0, hi=1.0)
    taper_mm: float = opt(0.0, "taper the ends of partial isocurves where Algorithm 1 ends them "
                          "(Section V; 0 = off)", unit="mm", lo=0.0, hi=1000.0,
                          flag="--hatch-taper", cli={"metavar": "MM"})
    min_run_mm: float = opt(0.3, "visible runs shorter than this are dropped", unit="mm", lo=0.0,
                            hi=1000.0)
    max_curves: int = opt(MAX_ISO_CURVES, "refuse hatchings estimated to need more iso-curves "
                          "than this (0: no limit)", lo=0,
                          raise_hint="raise it with --opt max_curves=N")
    c: float = opt(None, "paper 001's c: with the silhouette shader, the power of Eq. 4 "
                   "(overrides gamma)", kind="float", lo=0.0, lo_open=True, hi=100.0)

    def check(self):
        if self.min_level > self.max_level:
            raise InputError(f"--hatch-min-level {self.min_level} is above the deepest level "
                             f"{self.max_level} (raise it with --opt max_level=N, at most "
                             f"{self.spec('max_level').hi:g}).")


# ---------------------------------------------------------------------------- boundary, outline
@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class BoundaryOptions(Options):
    """Visible boundary (and iso) curves: :func:`textart_addon.core.styles.boundary.boundary_style`."""
    _label = "boundary"
    _aliases = {"color": "line_color"}
    line_width: float = opt(0.35, "line width", unit="mm", lo=0.0, lo_open=True, hi=100.0)
    iso: int = opt(0, "also draw this many interior iso curves per direction", lo=0, hi=1000)
    step_mm: float = opt(0.4, "sampling step along the curves", unit="mm", lo=0.0, lo_open=True,
                         hi=100.0)
    zbuffer_resolution: int = _zbuffer(1200)
    line_color: tuple = opt((0.0, 0.0, 0.0), "line colour (RGB 0-1)", kind="rgb", lo=0.0, hi=1.0)


@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class OutlineOptions(Options):
    """Silhouettes and boundaries overlay (``--outline``):
    :func:`textart_addon.core.styles.outline.outline_style`."""
    _label = "outline"
    _aliases = {"color": "line_color"}
    enabled: bool = opt(False, "also draw the visible silhouettes and patch boundaries (layer "
                        "'outline')", flag="--outline", cli={"action": "store_true"})
    width: float = opt(0.35, "line width of the outlines", unit="mm", lo=0.0, lo_open=True,
                       hi=100.0, soft_lo=0.01, soft_hi=3.0, flag="--outline-width",
                       cli={"metavar": "MM"})
    silhouettes: bool = opt(True, "draw the silhouettes")
    boundaries: bool = opt(True, "draw the open or creased boundaries")
    creases: bool = opt(False, "interior C0 knot lines (accepted, not implemented)")
    line_color: tuple = opt((0.0, 0.0, 0.0), "line colour (RGB 0-1)", kind="rgb", lo=0.0, hi=1.0)
    tolerance: float = opt(0.05, "page tolerance of collapsed / seam boundary curves", unit="mm",
                           lo=0.0, lo_open=True, hi=100.0)
    layer: str = opt("outline", "drawing layer of the outlines")
    grid_mm: float = opt(1.0, "silhouette search grid step on the page", unit="mm", lo=0.0,
                         lo_open=True, hi=100.0)
    min_per_span: int = opt(4, "silhouette grid: samples per knot span at least", lo=1, hi=1000)
    max_grid: int = opt(1200, "silhouette grid: samples per direction at most", lo=2, hi=100_000)
    step_mm: float = opt(0.3, "resampling step of the curves", unit="mm", lo=0.0, lo_open=True,
                         hi=100.0)
    min_run_mm: float = opt(0.3, "visible runs shorter than this are dropped", unit="mm", lo=0.0,
                            hi=1000.0)
    silhouette_push_px: float = opt(2.0, "depth push of silhouette samples", unit="px", lo=0.0,
                                    hi=1000.0)
    nudge_px: float = opt(1.5, "silhouette samples are tested this far inside the surface",
                          unit="px", lo=0.0, hi=1000.0)
    zbuffer_resolution: int = _zbuffer(1200)
    join_mm: float = opt(0.02, "visible runs whose ends are this close are joined", unit="mm",
                         lo=0.0, hi=100.0)
    crease_deg: float = opt(30.0, "a shared boundary is drawn where the normals differ by more "
                            "than this (0: always)", unit="degree", lo=0.0, hi=180.0)




# ---------------------------------------------------------------------------- shadows
@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class ShadowOptions(Options):
    """Cast shadows (issue 16): :func:`textart_addon.core.scene.shadow.cast_shadows` (shadow maps
    from each light) or, in Blender, ``blender/shadow.py`` (BVH ray casts). The caster built
    from these goes to ``ShadingOptions.shadows``."""
    _label = "shadow"
    enabled: bool = opt(None, "cast shadows: in shadow only the ambient term is left (default: on "
                        "for Blender scenes whose light casts shadows, off for built-in models; "
                        "--no-shadows turns them off)", kind="bool", flag="--shadows",
                        cli={"action": "store_true"})
    resolution: int = opt(512, "shadow-map pixels of the larger side (core shadow maps)", unit="px",
                          lo=16, hi=8192, soft_lo=128, soft_hi=4096, flag="--shadow-resolution",
                          cli={"metavar": "PX"})
    softness: float = opt(0.0, "penumbra radius as a fraction of the model size (0: hard)", lo=0.0,
                          hi=0.2, soft_hi=0.05, flag="--shadow-softness", cli={"metavar": "F"})
    bias: float = opt(1.5, "constant depth bias against self-shadowing, in shadow-map pixels "
                      "(Blender: quarter triangle edges)", unit="px", lo=0.0, hi=20.0,
                      flag="--shadow-bias", cli={"metavar": "PX"})
    samples: int = opt(12, "penumbra samples (PCF taps / rays) when softness > 0", lo=1, hi=64,
                       flag="--shadow-samples", cli={"metavar": "N"})

# ---------------------------------------------------------------------------- page, output
@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class PageOptions(Options):
    """Page, camera and visibility of the scene the styles draw
    (:func:`textart_addon.core.pipeline.build_scene`)."""
    _label = "page"
    view: tuple = opt(None, "direction toward the viewer (default 1 -2 1)", kind="vec3",
                      flag="--view", cli={"nargs": 3, "metavar": ("X", "Y", "Z")})
    light: tuple = opt(None, "direction toward the light (default 1 -1 1.5)", kind="vec3",
                       flag="--light", cli={"nargs": 3, "metavar": ("X", "Y", "Z")})
    ortho: bool = opt(False, "orthographic view (default perspective)", flag="--ortho",
                      cli={"action": "store_true"})
    page: str = opt("A4-auto", "page size: A5, A4, A3, A2, Letter, Legal, Square, "
                    "'-landscape'/'-auto' suffix", flag="--page")
    width: float = opt(None, "page width (with --height)", kind="float", unit="mm", lo=MIN_PAGE_MM,
                       hi=MAX_PAGE_MM, flag="--width")
    height: float = opt(None, "page height (with --width)", kind="float", unit="mm",
                        lo=MIN_PAGE_MM, hi=MAX_PAGE_MM, flag="--height")
    margin: float = opt(10.0, "page margin", unit="mm", lo=0.0, hi=10_000.0, flag="--margin")
    zoom: float = opt(None, "close-up (papers' enlarged regions, Fig. 8b/12): magnify the "
                      "picture FACTOR times", kind="float", lo=0.0, lo_open=True, hi=1e6,
                      flag="--zoom")
    zoom_center: tuple = opt(None, "with --zoom: page point (mm, origin bottom-left) of the "
                             "un-zoomed picture that becomes the page centre", kind="vec2",
                             unit="mm", flag="--zoom-center",
                             cli={"nargs": 2, "metavar": ("X_MM", "Y_MM")})
    resolution: int = opt(None, "depth map resolution in pixels of the larger side (z-buffer, "
                          "Cycles depth pass, ray casts)", kind="int", unit="px", lo=2,
                          hi=MAX_RESOLUTION, soft_lo=16, soft_hi=8000, flag="--resolution")
    visibility: str = opt(None, "hidden-line test: zbuffer (TextArt's numpy z-buffer), cycles "
                          "(Blender's Cycles depth pass) or bvh (ray casts against Blender's "
                          "meshes); default cycles for Blender scenes seen by the scene camera, "
                          "zbuffer otherwise", kind="choice", choices=("zbuffer", "cycles", "bvh"),
                          flag="--visibility")

    def check(self):
        if (self.width is None) != (self.height is None):
            raise InputError("--width and --height must be given together (page size in mm).")


@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class OutputOptions(Options):
    """The files of a batch run (written all or none)."""
    _label = "output"
    svg: str = opt(None, "SVG file (Inkscape layers)", kind="str", flag="--svg",
                   cli={"metavar": "OUT"})
    ps: str = opt(None, "PostScript (EPS when the name ends in .eps)", kind="str", flag="--ps",
                  cli={"metavar": "OUT"})
    png: str = opt(None, "PNG preview", kind="str", flag="--png", cli={"metavar": "OUT"})
    dpi: float = opt(150.0, "PNG resolution", unit="dpi", lo=1.0, hi=10_000.0, flag="--dpi")
    stats: str = opt(None, "statistics as JSON (counts, seconds per stage)", kind="str",
                     flag="--stats", cli={"metavar": "OUT.json"})


@options_class        # dataclass(init=False, repr=False, eq=False): Options has those, frozen
class MeshOptions(Options):
    """Triangle meshes drawn on their UV islands (``--mesh FILE``, MESH objects of a Blender
    scene; :mod:`textart_addon.blender.mesh`, :mod:`textart_addon.core.geometry.mesh`)."""
    _label = "mesh"
    uv_map: str = opt(None, "meshes: the UV map to use (default: the active one)", kind="str",
                      flag="--uv-map", cli={"metavar": "NAME"})
    uv_projection: str = opt(None, "meshes without a UV map: unwrap a temporary copy with "
                             "Blender's projection (default: report and skip them)",
                             kind="choice", choices=UV_PROJECTIONS, flag="--uv-projection")
    max_triangles: int = opt(MAX_MESH_TRIANGLES, "refuse meshes with more triangles than this",
                             lo=1, hi=50_000_000)
