"""``clamber evaluate KIND``: the core dispatches to the kinds plugins register, and names the rest."""
from __future__ import annotations

from clamber.app.cli import main


def test_unknown_evaluation_kind_is_one_line_and_exit_2(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["evaluate", "no_such_kind"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("clamber: error: evaluate: unknown kind 'no_such_kind'; available:")


def test_evaluate_without_kind_prints_usage_and_exits_2(capsys) -> None:  # type: ignore[no-untyped-def]
    assert main(["evaluate"]) == 2
    assert capsys.readouterr().out.startswith("usage: clamber evaluate KIND")
