"""core/records: ``@record`` behaves as the ``@dataclass`` it replaces, case by case."""
import dataclasses
from dataclasses import dataclass, field

import pytest

from textart_addon.core.records import record


def _pair(frozen):
    """The same class declared with @dataclass and with @record."""
    def body():
        class C:
            a: int
            b: str = "x"
            c: list = field(default_factory=list)
            d: int = field(default=7, repr=False, compare=False)
            e: int = field(default=0, init=False)

            def __post_init__(self):
                object.__setattr__(self, "e", self.a * 2)
        return C
    return (dataclass(frozen=frozen)(body()), record(frozen=frozen)(body()))


def _outcome(fn):
    try:
        return ("ok", fn())
    except Exception as e:          # the same exception type (messages may word it differently)
        return ("raises", type(e))


@pytest.mark.parametrize("frozen", [False, True])
def test_record_matches_dataclass(frozen):
    D, R = _pair(frozen)
    calls = [((1,), {}), ((1, "y"), {}), ((), {"a": 3, "c": [1]}), ((1, "y", [2], 5), {}),
             ((), {}), ((1,), {"zz": 1}), ((1,), {"a": 2}), ((1, "y", [], 4, 9), {}),
             ((), {"a": 1, "e": 3})]
    for args, kw in calls:
        d, r = _outcome(lambda: D(*args, **kw)), _outcome(lambda: R(*args, **kw))
        assert d[0] == r[0], (args, kw, d, r)
        if d[0] == "raises":
            assert d[1] is r[1], (args, kw)
            continue
        d, r = d[1], r[1]
        assert repr(d) == repr(r)                        # the same qualified name, fields
        assert dataclasses.astuple(d) == dataclasses.astuple(r)
        assert [f.name for f in dataclasses.fields(d)] == [f.name for f in dataclasses.fields(r)]
        assert (r == R(*args, **kw)) and (d == D(*args, **kw))
        assert (r == dataclasses.replace(r, d=99)) == (d == dataclasses.replace(d, d=99))
        assert (r == dataclasses.replace(r, a=99)) == (d == dataclasses.replace(d, a=99))
        assert r != d                                    # another class: never equal
        if len(args) < 3 and "c" not in kw:              # the factory runs per instance
            assert r.c == [] and r.c is not R(*args, **kw).c
        if frozen:
            assert _outcome(lambda: hash(r))[0] == _outcome(lambda: hash(d))[0]
            t = R(r.a, r.b, tuple(r.c))             # hashable fields
            assert hash(t) == hash(R(r.a, r.b, tuple(r.c))) == hash(dataclasses.replace(t, d=123))
            for fn in (lambda: setattr(r, "a", 5), lambda: delattr(r, "a")):
                assert _outcome(fn) == ("raises", dataclasses.FrozenInstanceError)
        else:
            assert _outcome(lambda: hash(r)) == _outcome(lambda: hash(d)) == ("raises", TypeError)
            r.a = 5
            assert r.a == 5
    assert R.__match_args__ == D.__match_args__ == ("a", "b", "c", "d")
    assert dataclasses.is_dataclass(R)


def test_record_keeps_methods_the_class_writes_and_subclasses_add_fields():
    @record
    class P:
        x: float = 0.0

        def __repr__(self):
            return "P!"

    @record
    class Q(P):
        y: float = 1.0

    assert repr(P()) == "P!" and Q(2.0, 3.0).y == 3.0 and Q(2.0).x == 2.0
    assert Q(1.0, 2.0) == Q(1.0, 2.0) and Q(1.0, 2.0) != Q(1.0, 3.0) and P(1.0) != Q(1.0)


def test_record_without_docstring_gets_one_without_inspect():
    @record
    class NoDoc:
        a: int
        b: float = 1.0
    assert NoDoc.__doc__ == "NoDoc(a, b)"
