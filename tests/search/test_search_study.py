import json

import numpy as np
import pytest

from activetouch.cli import main
from activetouch.experiments.study import (
    Budget,
    Case,
    curves_figure,
    default_cases,
    load_summary,
    run_case,
    run_study,
    save,
    summarise,
    tables_markdown,
)

TINY = Budget(stochastic=30, bo_init=4, bo_trials=3)


def test_default_cases_cover_tables_a2_to_a6():
    cases = default_cases()
    assert len(cases) == 12 * 3 + 12 * 2
    assert Case("bayes-ei", "paraboloid", 1.0) in cases and Case("ce", "ackley") in cases
    assert default_cases(["xnes"], ["ackley"]) == [Case("xnes", "ackley")]
    with pytest.raises(ValueError, match="unknown optimiser"):
        default_cases(["nes"])


def test_run_case_metrics_are_those_of_the_recommendation():
    r = run_case(Case("xnes", "branin"), run=0, budget=TINY)
    assert r["trials"] == 30 and r["popsize"] == 6
    assert r["residual_error"] == r["curve_error"][-1] and r["curve_trials"][-1] == 30
    assert r["shortfall"] >= 0
    b = run_case(Case("bayes-pi", "paraboloid", 0.1), run=1, budget=TINY)
    assert b["trials"] == 7 and b["bo_init"] == 4
    again = run_case(Case("bayes-pi", "paraboloid", 0.1), run=1, budget=TINY)
    assert again["residual_error"] == b["residual_error"]


def test_summary_and_tables():
    results = [run_case(Case("snes", "ackley"), run, TINY) for run in range(3)]
    s = summarise(results)[Case("snes", "ackley")]
    errors = [r["residual_error"] for r in results]
    assert s["error_mean"] == pytest.approx(np.mean(errors))
    assert s["error_sd"] == pytest.approx(np.std(errors, ddof=1))
    text = tables_markdown(summarise(results))
    assert "### Table A.2: stochastic optimisers, 30 trials, noise-free" in text
    row = next(line for line in text.splitlines() if line.startswith("| snes |"))
    assert f"{s['error_mean']:.3f} ± {s['error_sd']:.3f}" in row
    assert "0.000 / 0.000" in row  # the dissertation's Ackley figures for SNES


def test_saved_summary_reloads_exactly(tmp_path):
    results = [run_case(Case(o, "paraboloid", 0.1), 0, TINY) for o in ("xnes", "bayes-ucb")]
    paths = save(results, tmp_path, stem="s")
    assert load_summary(paths["json"]) == summarise(results)
    assert paths["tables"].read_text() == tables_markdown(summarise(results))


def test_cli_benchmark_writes_its_outputs(tmp_path, capsys):
    status = main(
        [
            "benchmark",
            "--runs", "2",
            "--optimisers", "xnes", "bayes-ei",
            "--functions", "paraboloid",
            "--noise", "1.0",
            "--trials", "20",
            "--bo-init", "4",
            "--bo-trials", "2",
            "--out", str(tmp_path),
        ]
    )  # fmt: skip
    assert status == 0
    out = capsys.readouterr().out
    assert "Table A.5" in out and "| xnes |" in out and "| bayes-ei |" in out
    data = json.loads((tmp_path / "appendix_a.json").read_text())
    assert len(data["runs"]) == 2 * 2 * 2
    assert (tmp_path / "appendix_a.png").stat().st_size > 10_000
    assert (tmp_path / "appendix_a.csv").read_text().count("\n") == 1 + 4


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--optimisers", "nes"], "unknown optimiser 'nes'"),
        (["--runs", "0"], "--runs must be at least 1"),
        (["--bo-init", "1"], "--bo-init must be at least 2"),
    ],
)
def test_cli_benchmark_errors_are_one_line(argv, message, capsys):
    assert main(["benchmark", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("activetouch benchmark: error: ") and message in err[-1]


def test_a_checkpointed_study_continues_without_repeating_runs(tmp_path):
    path = tmp_path / "runs.jsonl"
    seen = []
    first = run_study([Case("snes", "paraboloid")], 2, TINY, checkpoint=path)
    with open(path, "a") as f:
        f.write('{"case": {"optimiser": "snes"')  # a run torn by a kill
    more = run_study(
        [Case("snes", "paraboloid")], 3, TINY, checkpoint=path, report=lambda r, *_: seen.append(r)
    )
    assert [r["run"] for r in seen] == [2]  # only the missing run was computed
    assert more[:2] == first and [r["run"] for r in more] == [0, 1, 2]
    again = run_study([Case("snes", "paraboloid")], 3, TINY, checkpoint=path)
    assert again == more


def test_cli_benchmark_without_a_bayesian_optimiser_draws_the_stochastic_row(tmp_path):
    # Issue 13: with no Bayesian case the empty Bayesian row failed on its log axes.
    argv = ["benchmark", "--runs", "1", "--optimisers", "xnes", "--functions", "branin"]
    assert main([*argv, "--noise", "--trials", "20", "--out", str(tmp_path)]) == 0
    assert (tmp_path / "appendix_a.png").stat().st_size > 10_000
    fig = curves_figure(load_summary(tmp_path / "appendix_a.json"))
    (ax,) = fig.axes
    assert ax.get_title() == "branin: stochastic"
    assert ax.get_xlabel().startswith("trial") and "optimum" in ax.get_ylabel()
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["xnes"]
