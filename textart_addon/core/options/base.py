"""The machinery of the typed options: :func:`opt` declares a field (default, bounds, unit, help,
CLI flag) and :class:`Options` validates every field once, when the object is built.

An options class is a frozen dataclass deriving from :class:`Options` whose fields are all
declared with :func:`opt`::

    @dataclass(frozen=True)
    class MyOptions(Options):
        width: float = opt(0.35, "line width", unit="mm", lo=0, lo_open=True, soft_hi=3,
                           flag="--my-width")

Values are coerced to the field's ``kind`` and checked against its hard bounds; a bad value
raises :class:`~textart_addon.core.errors.InputError` whose message names the CLI flag
(``--my-width must be ...``; fields without a flag are named ``--opt width``).  Soft bounds are
only UI hints (Blender's ``soft_min`` / ``soft_max``).  Text values (``--opt KEY=VALUE``) are
parsed by :meth:`Options.parse_value` with the field's kind: the core has no argparse.
"""
from __future__ import annotations

import dataclasses
import math
import reprlib
from dataclasses import dataclass
from typing import Any

from ..errors import InputError
from ..records import record

__all__ = ["opt", "Options", "OptionSpec", "KINDS", "options_class"]

#: kinds of option values (how text is parsed, what is checked)
KINDS = ("float", "int", "bool", "str", "choice", "vec2", "vec3", "rgb", "names", "factors",
         "shader", "file", "object")


@record(frozen=True)
class OptionSpec:
    """Everything declared about one option field (``dataclasses.field(metadata={'spec': ...})``)."""
    name: str
    default: Any
    help: str
    kind: str = "float"
    unit: str = ""
    lo: float | None = None             # hard bounds (None: unbounded)
    hi: float | None = None
    lo_open: bool = False               # True: lo itself is refused
    hi_open: bool = False
    soft_lo: float | None = None        # UI hints only
    soft_hi: float | None = None
    choices: tuple = ()
    flag: str | None = None             # the batch CLI flag ('--hatch-noise'); None: --opt only
    cli: dict = dataclasses.field(default_factory=dict)   # argparse extras: action, metavar, nargs
    none: bool = False                  # None accepted (meaning: "automatic", see help)
    raise_hint: str = ""                # how the user raises a work limit ("--opt max_curves=N")

    @property
    def where(self):
        """How the user names this option: its flag, else ``--opt NAME``."""
        return self.flag or f"--opt {self.name}"

    def bounds_text(self):
        """``[lo, hi]`` / ``(lo, hi]`` ... in words for messages and help."""
        if self.lo is None and self.hi is None:
            return ""
        lo = "-inf" if self.lo is None else f"{self.lo:g}"
        hi = "inf" if self.hi is None else f"{self.hi:g}"
        return f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}{')' if self.hi_open or self.hi is None else ']'}"


def opt(default, help, *, kind=None, unit="", lo=None, hi=None, lo_open=False, hi_open=False,
        soft_lo=None, soft_hi=None, choices=(), flag=None, cli=None, none=None, raise_hint=""):
    """A dataclass field carrying its :class:`OptionSpec` (``metadata['spec']``).

    ``kind`` defaults from the default value (float / int / bool / str; ``choices`` -> choice).
    ``none`` (default: ``default is None``) lets None through (an automatic value)."""
    if not help or not str(help).strip():
        raise TypeError("every option needs a one-line help text")
    if kind is None:
        if choices:
            kind = "choice"
        elif isinstance(default, bool):
            kind = "bool"
        elif isinstance(default, int):
            kind = "int"
        elif isinstance(default, float):
            kind = "float"
        elif isinstance(default, str):
            kind = "str"
        else:
            raise TypeError(f"give kind= for an option whose default is {default!r}")
    if kind not in KINDS:
        raise TypeError(f"unknown option kind {kind!r}")
    spec = dict(default=default, help=str(help), kind=kind, unit=unit, lo=lo, hi=hi,
                lo_open=lo_open, hi_open=hi_open, soft_lo=soft_lo, soft_hi=soft_hi,
                choices=tuple(choices), flag=flag, cli=dict(cli or {}),
                none=(default is None) if none is None else bool(none), raise_hint=raise_hint)
    if isinstance(default, (list, dict, set)):
        raise TypeError("option defaults must be immutable (tuple, not list)")
    return dataclasses.field(default=default, metadata={"spec": spec})


# ---------------------------------------------------------------------------- coercion
def _g(x):
    """A bound or value in messages: integers exactly, else %g."""
    x = float(x)
    return str(int(x)) if x == int(x) and abs(x) < 1e15 else f"{x:g}"


def _num(spec, value, integer):
    w = spec.where
    what = "an integer" if integer else "a number"
    if isinstance(value, bool) or value is None or isinstance(value, (str, bytes)):
        raise InputError(f"{w} must be {what}, got {value!r}.")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{w} must be {what}, got {value!r}.") from None
    if math.isnan(x) and (spec.lo is not None or spec.hi is not None):
        raise InputError(f"{w} {_bounds_phrase(spec, True, spec.hi is not None, integer)}, got nan.")
    if not math.isfinite(x):
        raise InputError(f"{w} must be a finite number, got {value!r}.")
    if integer:
        if x != int(x):
            raise InputError(f"{w} must be an integer, got {value!r}.")
        x = int(x)
    _check_bounds(spec, x, integer)
    return x


def _bounds_phrase(spec, low, high, integer=False):
    """'must be zero or a positive number (mm)', 'must be at most 30 px' ... for the violated
    side(s)."""
    u = spec.unit if spec.unit and spec.unit not in ("1",) else ""
    sp = f" {u}" if u else ""
    noun = "integer" if integer else "number"
    lo, hi = spec.lo, spec.hi
    parts = []
    if low and lo is not None:
        if lo == 0:
            parts.append((f"must be a positive {noun}" if spec.lo_open else
                          f"must be zero or a positive {noun}") + (f" ({u})" if u else ""))
        else:
            parts.append(f"must be greater than {_g(lo)}{sp}" if spec.lo_open else
                         f"must be at least {_g(lo)}{sp}")
    if high and hi is not None:
        txt = f"less than {_g(hi)}{sp}" if spec.hi_open else f"at most {_g(hi)}{sp}"
        parts.append(("and " if parts else "must be ") + txt)
    if not parts:
        parts.append(f"must be a {noun}")
    return " ".join(parts)


def _check_bounds(spec, x, integer=False):
    lo, hi = spec.lo, spec.hi
    bad_lo = lo is not None and (x <= lo if spec.lo_open else x < lo)
    bad_hi = hi is not None and (x >= hi if spec.hi_open else x > hi)
    if not (bad_lo or bad_hi):
        return
    hint = f" ({spec.raise_hint})" if spec.raise_hint and bad_hi else ""
    raise InputError(f"{spec.where} {_bounds_phrase(spec, bad_lo, bad_hi, integer)}{hint}, "
                     f"got {_g(x)}.")


def _vec(spec, value, n):
    try:
        seq = tuple(value)
    except TypeError:
        raise InputError(f"{spec.where} must be {n} numbers, got {value!r}.") from None
    if len(seq) != n or any(isinstance(v, (bool, str, bytes)) for v in seq):
        raise InputError(f"{spec.where} must be {n} numbers, got {value!r}.")
    try:
        out = tuple(float(v) for v in seq)
    except (TypeError, ValueError):
        raise InputError(f"{spec.where} must be {n} numbers, got {value!r}.") from None
    if not all(math.isfinite(v) for v in out):
        raise InputError(f"{spec.where} must be {n} finite numbers, got {value!r}.")
    for v in out:
        _check_bounds(spec, v)
    return out


def coerce(spec, value):
    """``value`` checked and converted to the kind of ``spec`` (raises InputError)."""
    if value is None and spec.none:
        return None
    k = spec.kind
    if k == "float":
        return _num(spec, value, False)
    if k == "int":
        return _num(spec, value, True)
    if k == "bool":
        if isinstance(value, (bool, int)) and not isinstance(value, float) and value in (0, 1):
            return bool(value)
        if hasattr(value, "dtype") and getattr(value, "shape", None) == ():
            return bool(value)
        raise InputError(f"{spec.where} must be true or false, got {value!r}.")
    if k in ("str", "choice"):
        if not isinstance(value, str):
            raise InputError(f"{spec.where} must be text, got {value!r}.")
        if spec.choices and value not in spec.choices:
            raise InputError(f"{spec.where} must be one of {', '.join(map(str, spec.choices))}, "
                             f"got {value!r}.")
        return value
    if k == "vec2":
        return _vec(spec, value, 2)
    if k in ("vec3", "rgb"):
        return _vec(spec, value, 3)
    if k == "shader":
        if callable(value):
            return value
        if not isinstance(value, str) or (spec.choices and value not in spec.choices):
            raise InputError(f"unknown shader {value!r}; choose one of "
                             f"{', '.join(spec.choices)} (or pass a callable).")
        return value
    if k == "names":
        if isinstance(value, (str, int)):
            value = (value,)
        try:
            seq = tuple(value)
        except TypeError:
            raise InputError(f"{spec.where} must be object names or indices, got {value!r}.") from None
        for v in seq:
            if not isinstance(v, (str, int)) or isinstance(v, bool):
                raise InputError(f"{spec.where} must be object names or indices, got {v!r}.")
        return seq
    if k == "factors":
        try:
            items = dict(value).items()
        except (TypeError, ValueError):
            raise InputError(f"{spec.where} must be NAME=FACTOR pairs, got {value!r}.") from None
        out = {}
        for name, f in items:
            try:
                f = float(f)
            except (TypeError, ValueError):
                raise InputError(f"{spec.where} factor for {name!r} must be a number, got {f!r}.") from None
            if not (math.isfinite(f) and f > 0):
                raise InputError(f"{spec.where} factor for {name!r} must be positive, got {f:g}.")
            out[str(name)] = f
        return _FrozenDict(out)
    if k == "file":
        if isinstance(value, (str, bytes)) or hasattr(value, "__fspath__"):
            if not str(value if not isinstance(value, bytes) else value.decode(errors="replace")).strip():
                raise InputError(f"{spec.where} needs a file name, got {value!r}.")
        return value                     # a path, or an already loaded object (a Font)
    return value                         # "object": callables, parameter objects


class _FrozenDict(dict):
    """A dict that is hashable and read-only (option values of frozen dataclasses)."""
    def __hash__(self):
        return hash(tuple(sorted(self.items())))

    def _ro(self, *a, **k):
        raise TypeError("option values are read-only")
    __setitem__ = __delitem__ = update = setdefault = pop = popitem = clear = _ro


def parse_text(spec, text):
    """The text of ``--opt NAME=TEXT`` as a value of ``spec``'s kind (then :func:`coerce`)."""
    t = str(text).strip()
    low = t.lower()
    k = spec.kind
    if spec.none and k not in ("str", "file") and low in ("none", "null", "auto"):
        return None
    if k == "bool":
        if low in ("1", "true", "yes", "on"):
            return True
        if low in ("0", "false", "no", "off"):
            return False
        raise InputError(f"{spec.where} must be true or false, got {text!r}.")
    if k in ("float", "int"):
        try:
            return int(t) if k == "int" else float(t)
        except ValueError:
            if k == "int":
                try:
                    return float(t)          # '2.0' is 2; '2.5' is refused by coerce
                except ValueError:
                    pass
            raise InputError(f"{spec.where} must be {'an integer' if k == 'int' else 'a number'}, "
                             f"got {text!r}.") from None
    if k in ("vec2", "vec3", "rgb"):
        parts = [p for p in t.replace(",", " ").split() if p]
        try:
            return tuple(float(p) for p in parts)
        except ValueError:
            raise InputError(f"{spec.where} must be numbers separated by commas, got {text!r}.") from None
    if k == "names":
        return tuple(p.strip() for p in t.split(",") if p.strip())
    if k == "factors":
        out = {}
        for item in (p for p in t.split(",") if p.strip()):
            if "=" not in item:
                raise InputError(f"{spec.where} needs NAME=FACTOR, got {item!r}.")
            name, f = item.rsplit("=", 1)
            try:
                out[name.strip()] = float(f)
            except ValueError:
                raise InputError(f"{spec.where} factor must be a number, got {f!r}.") from None
        return out
    if k == "object":
        raise InputError(f"option {spec.name} cannot be given as text (it takes a Python object).")
    return t


def options_class(cls):
    """The decorator of the option classes: ``dataclass(init=False, repr=False, eq=False)`` on a
    subclass of :class:`Options`, which supplies those methods and the frozen assignment guard."""
    if not issubclass(cls, Options):
        raise TypeError(f"{cls.__name__} is not a subclass of Options")
    return dataclass(init=False, repr=False, eq=False)(cls)


# ---------------------------------------------------------------------------- the base class
class Options:
    """Base of every options class: validates and coerces its fields once, in ``__post_init__``.

    Read access by name (``opts['tolerance']``) is allowed for code that looked options up in
    dicts; :meth:`replace` returns a validated copy; :meth:`from_kwargs` builds one from keyword
    arguments, refusing unknown names.

    The option classes of :mod:`.models` are declared with :func:`options_class`
    (``dataclass(init=False, repr=False, eq=False)``): their ``__init__``, ``__repr__``,
    ``__eq__``, ``__hash__`` and the frozen ``__setattr__`` / ``__delattr__`` are the ones written
    once here, not compiled per class at every import (they were a third of the options' import
    time).  They behave as ``dataclass(frozen=True)``'s: the same arguments (positional or by
    keyword, every field has its default), the same TypeErrors, ``FrozenInstanceError`` on
    assignment.  A plain ``@dataclass(frozen=True)`` subclass (the docstring's example) still
    works: it generates its own."""

    #: name used in messages ("unknown text option(s): ...")
    _label = "style"
    #: old keyword names accepted by :meth:`from_kwargs` -> field names
    _aliases = {}

    def __init__(self, *args, **kwargs):
        cls = self.__class__
        table = cls.__dict__.get("_init_cache")
        if table is None:
            table = tuple((f.name, f.default) for f in dataclasses.fields(cls))
            for n, default in table:
                if default is dataclasses.MISSING:
                    raise TypeError(f"{cls.__name__}.{n} is not declared with opt()")
            type.__setattr__(cls, "_init_cache", table)
        if len(args) > len(table):
            raise TypeError(f"{cls.__qualname__}.__init__() takes from 1 to {len(table) + 1} "
                            f"positional arguments but {len(args) + 1} were given")
        if kwargs:
            names = {n for n, _ in table}
            for k in kwargs:
                if k not in names:
                    raise TypeError(f"{cls.__qualname__}.__init__() got an unexpected keyword "
                                    f"argument {k!r}")
            for n, _ in table[:len(args)]:
                if n in kwargs:
                    raise TypeError(f"{cls.__qualname__}.__init__() got multiple values for "
                                    f"argument {n!r}")
        setattr_ = object.__setattr__
        for (n, default), v in zip(table, args):
            setattr_(self, n, v)
        for n, default in table[len(args):]:
            setattr_(self, n, kwargs.get(n, default))
        self.__post_init__()

    def __setattr__(self, name, value):
        raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name):
        raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")

    def __post_init__(self):
        for f in dataclasses.fields(self):
            spec = self.spec(f.name)
            object.__setattr__(self, f.name, coerce(spec, getattr(self, f.name)))
        self.check()

    def check(self):
        """Checks across fields (override; raise InputError)."""

    # -- what dataclass(repr=True, eq=True, frozen=True) would generate, written once here: the
    #    option classes pass ``repr=False, eq=False`` (not compiling three methods per class at
    #    import); the same results, field by field in declaration order.
    @reprlib.recursive_repr()
    def __repr__(self):
        return (f"{self.__class__.__qualname__}("
                f"{', '.join(f'{n}={getattr(self, n)!r}' for n in self.names())})")

    def __eq__(self, other):
        if other.__class__ is self.__class__:
            names = self.names()
            return (tuple(getattr(self, n) for n in names) ==
                    tuple(getattr(other, n) for n in names))
        return NotImplemented

    def __hash__(self):
        return hash(tuple(getattr(self, n) for n in self.names()))

    # -- introspection
    @classmethod
    def specs(cls):
        """``{name: OptionSpec}`` of every field, in declaration order."""
        got = cls.__dict__.get("_specs_cache")
        if got is None:
            got = {}
            for f in dataclasses.fields(cls):
                meta = f.metadata.get("spec")
                if meta is None:
                    raise TypeError(f"{cls.__name__}.{f.name} is not declared with opt()")
                got[f.name] = OptionSpec(name=f.name, **meta)
            setattr(cls, "_specs_cache", got)
        return got

    @classmethod
    def spec(cls, name):
        return cls.specs()[name]

    @classmethod
    def names(cls):
        got = cls.__dict__.get("_names_cache")
        if got is None:
            got = tuple(cls.specs())
            setattr(cls, "_names_cache", got)
        return got

    def __getitem__(self, name):
        if name not in self.specs():
            raise KeyError(name)
        return getattr(self, name)

    def get(self, name, default=None):
        return getattr(self, name) if name in self.specs() else default

    def to_dict(self):
        return {n: getattr(self, n) for n in self.specs()}

    def replace(self, **changes):
        """A validated copy with ``changes`` (unknown names refused)."""
        return self.from_kwargs(**dict(self.to_dict(), **changes))

    # -- construction
    @classmethod
    def from_kwargs(cls, **kwargs):
        """Build from keyword arguments: aliases mapped, unknown names refused."""
        kw = {}
        for k, v in kwargs.items():
            k = cls._aliases.get(k, k)
            kw[k] = v
        unknown = sorted(set(kw) - set(cls.specs()))
        if unknown:
            raise InputError(f"unknown {cls._label} option(s): {', '.join(unknown)}; valid: "
                             f"{', '.join(sorted(cls.specs()))}.")
        return cls(**kw)

    @classmethod
    def parse_value(cls, name, text):
        """The value of option ``name`` from its text (``--opt name=text``), not yet checked."""
        name = cls._aliases.get(name, name)
        if name not in cls.specs():
            raise InputError(f"unknown {cls._label} option: {name}; valid: "
                             f"{', '.join(sorted(cls.specs()))}.")
        return parse_text(cls.spec(name), text)
