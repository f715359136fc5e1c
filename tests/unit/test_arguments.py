"""clamber.app.arguments: the one key=value parser of every command."""
from __future__ import annotations

import pytest

from clamber.app.arguments import Option, override_key, parse_arguments
from clamber.errors import InputError

OPTIONS = {"n": Option(20000, int, gt=0), "out": Option("data/d", str), "w": Option(1.0, float, ge=0),
           "backend": Option("loky", str, choices=("loky", "ray")), "resume": Option(True, bool),
           "range": Option("", str), "limit": Option(None, float, gt=0), "seeds": Option([0], list)}


def test_values_are_read_with_hydra_grammar_and_typed() -> None:
    args = parse_arguments(["plan.json", "n=1e5", "out=a/b", "range=0:4", "limit=null", "resume=false",
                            "seeds=[1,2]"], OPTIONS, "cmd", positional=1)
    assert args.positional == ["plan.json"]
    assert args.options == {"n": 100000, "out": "a/b", "w": 1.0, "backend": "loky", "resume": False,
                            "range": "0:4", "limit": None, "seeds": [1, 2]}
    assert args.given == {"n", "out", "range", "limit", "resume", "seeds"}


@pytest.mark.parametrize("argv, message", [
    (["n=0"], "cmd: n must be > 0, got 0"),
    (["n=abc"], "cmd: n must be an integer, got 'abc'"),
    (["n=1.7"], "cmd: n must be an integer, got '1.7'"),
    (["w=-20"], "cmd: w must be ≥ 0, got -20"),
    (["w=nan"], "cmd: w must be a finite number, got nan"),
    (["w=inf"], "cmd: w must be a finite number, got inf"),
    (["backend=dask"], "cmd: backend must be one of ['loky', 'ray'], got 'dask'"),
    (["resume=1"], "cmd: resume must be true or false, got '1'"),
    (["out=null"], "cmd: out must be a string, got null"),
    (["zz=1"], "cmd: unknown option 'zz'"),
    (["n=1", "n=2"], "cmd: n given twice"),
    (["n=1,2"], "cmd: 'n=1,2' is a sweep"),
    (["n=[1"], "cmd: cannot parse 'n=[1'"),
    (["extra"], "cmd: unexpected argument 'extra'"),
])
def test_bad_arguments_are_one_line_naming_the_key(argv: list[str], message: str) -> None:
    with pytest.raises(InputError) as info:
        parse_arguments(argv, OPTIONS, "cmd")
    assert str(info.value).startswith(message)
    assert "\n" not in str(info.value)


def test_usage_replaces_the_message_on_a_wrong_positional_count() -> None:
    with pytest.raises(InputError, match="^usage: cmd PLAN$"):
        parse_arguments([], OPTIONS, "cmd", positional=1, usage="usage: cmd PLAN")


def test_override_key() -> None:
    assert [override_key(t) for t in ("a.b=1", "+c=2", "++d=3", "~e")] == ["a.b", "c", "d", "e"]
