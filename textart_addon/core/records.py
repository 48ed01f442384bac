"""``@record``: a dataclass whose methods are written once, here, instead of compiled per class.

``dataclasses.dataclass`` writes the source of ``__init__``, ``__repr__``, ``__eq__`` (and for
``frozen=True`` ``__setattr__``, ``__delattr__``, ``__hash__``) for every class and compiles it
with ``exec`` when the module is imported: ~0.5-4 ms per class, about 13 ms of the batch CLI's
imports (a third of them) for classes most runs never instantiate.  ``record`` is
``dataclass(init=False, repr=False, eq=False)`` -- the fields, ``dataclasses.fields``,
``replace``, ``asdict``, ``is_dataclass`` and ``__match_args__`` as before -- plus the generic
methods below, which behave as the generated ones: the same arguments (positional or keyword,
defaults and default factories, ``field(init=False)``), ``__post_init__``, the same TypeErrors,
``FrozenInstanceError`` on assignment when ``frozen``, equality and (frozen) hashing over the
``compare`` fields in declaration order, ``repr`` over the ``repr`` fields.

Instantiation costs a few microseconds more than a generated ``__init__``: meant for classes
made a handful of times per run (scenes, lights, results, specs), not per stroke or per piece.
"""
from __future__ import annotations

import dataclasses
import reprlib

__all__ = ["record"]

_MISSING = dataclasses.MISSING


def record(cls=None, /, *, frozen=False):
    """Class decorator: ``@record`` or ``@record(frozen=True)`` (see the module docstring)."""
    def wrap(c):
        if not c.__doc__:       # dataclass would make one with inspect.signature (~7 ms cold)
            c.__doc__ = f"{c.__name__}({', '.join(c.__dict__.get('__annotations__', {}))})"
        c = dataclasses.dataclass(init=False, repr=False, eq=False)(c)
        for name in ("__init__", "__repr__", "__eq__"):
            if name not in c.__dict__:
                setattr(c, name, _METHODS[name])
        if frozen:
            c.__setattr__ = _frozen_setattr
            c.__delattr__ = _frozen_delattr
            c.__hash__ = _hash
        else:
            c.__hash__ = None               # as dataclass(eq=True): mutable, so unhashable
        return c
    return wrap if cls is None else wrap(cls)


def _table(cls):
    """``(init fields, non-init fields, init names)`` of ``cls``: tuples of ``(name, default,
    factory)`` and the frozenset of the init fields' names."""
    got = cls.__dict__.get("_record_table")
    if got is None:
        init, rest = [], []
        for f in dataclasses.fields(cls):
            (init if f.init else rest).append((f.name, f.default, f.default_factory))
        got = (tuple(init), tuple(rest), frozenset(n for n, _, _ in init))
        type.__setattr__(cls, "_record_table", got)
    return got


def _init(self, *args, **kwargs):
    cls = self.__class__
    init, rest, names = _table(cls)
    if len(args) > len(init):
        raise TypeError(f"{cls.__qualname__}.__init__() takes {len(init) + 1} positional "
                        f"arguments but {len(args) + 1} were given")
    if kwargs:
        bad = kwargs.keys() - names
        if bad:
            raise TypeError(f"{cls.__qualname__}.__init__() got an unexpected keyword argument "
                            f"{min(bad)!r}")
        for n, _, _ in init[:len(args)]:
            if n in kwargs:
                raise TypeError(f"{cls.__qualname__}.__init__() got multiple values for "
                                f"argument {n!r}")
    put = object.__setattr__
    for (n, _, _), v in zip(init, args):
        put(self, n, v)
    missing = []
    for n, default, factory in init[len(args):]:
        if n in kwargs:
            put(self, n, kwargs[n])
        elif default is not _MISSING:
            put(self, n, default)
        elif factory is not _MISSING:
            put(self, n, factory())
        else:
            missing.append(n)
    if missing:
        raise TypeError(f"{cls.__qualname__}.__init__() missing {len(missing)} required argument(s): "
                        f"{', '.join(repr(n) for n in missing)}")
    for n, default, factory in rest:
        if default is not _MISSING:
            put(self, n, default)
        elif factory is not _MISSING:
            put(self, n, factory())
    post = getattr(self, "__post_init__", None)
    if post is not None:
        post()


def _compared(obj):
    return tuple(getattr(obj, f.name) for f in dataclasses.fields(obj) if f.compare)


@reprlib.recursive_repr()
def _repr(self):
    return (f"{self.__class__.__qualname__}("
            f"{', '.join(f'{f.name}={getattr(self, f.name)!r}' for f in dataclasses.fields(self) if f.repr)})")


def _eq(self, other):
    if other.__class__ is self.__class__:
        return _compared(self) == _compared(other)
    return NotImplemented


def _hash(self):
    return hash(_compared(self))


def _frozen_setattr(self, name, value):
    raise dataclasses.FrozenInstanceError(f"cannot assign to field {name!r}")


def _frozen_delattr(self, name):
    raise dataclasses.FrozenInstanceError(f"cannot delete field {name!r}")


_METHODS = {"__init__": _init, "__repr__": _repr, "__eq__": _eq}
