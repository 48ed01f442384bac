"""argparse flags generated from the typed options (:mod:`textart_addon.core.options`).

Every option field that declares a ``flag`` gets one argparse flag (dest: the flag's name with
``_``, default None so that only given flags reach the options); a flag shared by several
options classes (``--shader``, ``--seed``) must be declared identically.  ``--opt KEY=VALUE``
sets any field of the selected style by name, typed by the model.
"""
from __future__ import annotations

from ..core.errors import InputError
from ..core.options import (PageOptions, OutputOptions, ShadingOptions, TextOptions,
                            HatchOptions, BoundaryOptions, OutlineOptions, MeshOptions,
                            ShadowOptions)
from ..core.styles import STYLES
from ..core.plotter.options import PlotterOptions
from ..farm.options import FarmOptions

#: argparse group of the flags first declared by each options class
GROUPS = ((PageOptions, "scene"), (MeshOptions, "scene"), (ShadingOptions, "style"), (OutlineOptions, "style"),
          (ShadowOptions, "shadows"),
          (TextOptions, "text style"), (HatchOptions, "hatching (paper 001)"),
          (BoundaryOptions, "boundary style"), (OutputOptions, "output"),
          (PlotterOptions, "plotter (needs vpype)"),
          (FarmOptions, "frames on Dask (--frames on several processes or machines)"))


def option_classes():
    """Every options class whose flags the CLI offers (page, output, outline, every style's)."""
    out = [c for c, _ in GROUPS]
    for st in STYLES.values():
        if st.options not in out:
            out.append(st.options)
    return out


def flag_table():
    """``{flag: (spec, [(options class, field name), ...])}`` over :func:`option_classes`;
    raises TypeError when one flag is declared differently in two places."""
    table = {}
    for cls in option_classes():
        for name, spec in cls.specs().items():
            if not spec.flag:
                continue
            if spec.flag in table:
                first = table[spec.flag][0]
                same = (first.kind, first.default, first.help, first.lo, first.hi, first.cli) == \
                       (spec.kind, spec.default, spec.help, spec.lo, spec.hi, spec.cli)
                if not same:
                    raise TypeError(f"flag {spec.flag} is declared differently in "
                                    f"{table[spec.flag][1][0][0].__name__} and {cls.__name__}")
                table[spec.flag][1].append((cls, name))
            else:
                table[spec.flag] = (spec, [(cls, name)])
    return table


def dest_of(flag):
    return flag.lstrip("-").replace("-", "_")


def _help(spec):
    h = spec.cli.get("help") or spec.help
    extra = []
    if spec.unit and spec.unit not in ("1",):
        extra.append(spec.unit)
    if spec.default not in (None, False, ()) and spec.cli.get("action") not in ("store_true",
                                                                                "store_false"):
        extra.append(f"default {spec.default:g}" if isinstance(spec.default, float)
                     else f"default {spec.default}")
    return h + (f" [{', '.join(extra)}]" if extra else "")


def argparse_kwargs(spec):
    """``add_argument`` keyword arguments of one option field."""
    kw = {"dest": dest_of(spec.flag), "default": None, "help": _help(spec).replace("%", "%%")}
    cli = dict(spec.cli)
    cli.pop("help", None)
    action = cli.pop("action", None)
    if action in ("store_true", "store_false"):
        kw["action"] = action
        return kw
    if action:
        kw["action"] = action
    k = spec.kind
    kw["type"] = cli.pop("type", {"float": float, "int": int, "vec2": float, "vec3": float,
                                  "rgb": float}.get(k, str))
    if k == "choice":
        kw["choices"] = list(spec.choices)
    if k in ("vec2", "vec3", "rgb"):
        kw.setdefault("nargs", {"vec2": 2}.get(k, 3))
    kw.update(cli)
    return kw


def add_option_flags(parser, groups=None):
    """Add one flag per declared option flag to ``parser`` (in argument groups)."""
    groups = dict(groups or {})
    titles = dict(GROUPS)
    styles = {st.options for st in STYLES.values()}
    for flag, (spec, owners) in flag_table().items():
        classes = [c for c, _ in owners]
        if sum(c in styles for c in classes) > 1:
            title = "style"                      # an option of several styles (--seed)
        else:
            title = titles.get(classes[0], classes[0].__name__)
        if title not in groups:
            groups[title] = parser.add_argument_group(title)
        groups[title].add_argument(flag, **argparse_kwargs(spec))
    return groups


def flag_values(args, cls):
    """``{field: value}`` of ``cls``'s fields whose flags were given on the command line."""
    out = {}
    for name, spec in cls.specs().items():
        if not spec.flag:
            continue
        v = getattr(args, dest_of(spec.flag), None)
        if v is None:
            continue
        if spec.kind == "factors":              # repeated NAME=FACTOR
            d = {}
            for item in v:
                d.update(spec_parse(cls, name, item))
            v = d
        elif spec.kind in ("vec2", "vec3", "rgb"):
            v = tuple(v)
        out[name] = v
    return out


def spec_parse(cls, name, text):
    return cls.parse_value(name, text)


def opt_values(items, cls):
    """``--opt KEY=VALUE`` list -> ``{field: value}`` typed by ``cls`` (unknown keys refused)."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise InputError(f"--opt needs KEY=VALUE, got {item!r}.")
        k, v = item.split("=", 1)
        k = k.strip().replace("-", "_")
        if not k:
            raise InputError(f"--opt needs KEY=VALUE, got {item!r}.")
        k = cls._aliases.get(k, k)
        out[k] = cls.parse_value(k, v)
    return out
