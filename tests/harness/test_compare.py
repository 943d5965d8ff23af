"""coland compare: one row per run folder, with the run judged against Table 2."""

from pathlib import Path

import pytest

from coland.analysis.compare import COLUMNS, CompareError, format_table, summarize
from coland.analysis.requirements import assess
from coland.api import run_scenario


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cmp") / "s1"
    run_scenario("scenario1", out=out, duration_s=20.0, figures=False)
    return out


def test_row_reads_metrics_and_judges_table2_like_the_optimiser(short_run):
    row = summarize(short_run)
    assert set(row) == {k for k, _, _ in COLUMNS}, "one value per column"
    res = run_scenario("scenario1", write=False, duration_s=20.0)
    a = assess([(short_run.name, res.telemetry, res.metrics)])
    assert row["table2"] == a.reason, "the column is the optimiser's own verdict"
    assert row["table2"].startswith("not landed: A1 time_limit"), "20 s is no landing"
    assert row["J1_total"] == res.metrics["fleet"]["J1_total"]
    assert row["max_abs_tvc_deg"] == max(m["max_abs_tvc_deg"]
                                         for m in res.metrics["agents"].values())
    text = format_table([row, row], markdown=True)
    assert text.count("\n") == 3 and "| Table 2 |" in text.splitlines()[0]


def test_a_folder_without_telemetry_is_a_compare_error(short_run, tmp_path):
    bad = tmp_path / "bad"
    bad.mkdir()
    for name in ("metrics.json", "manifest.json"):
        (bad / name).write_bytes((short_run / name).read_bytes())
    with pytest.raises(CompareError, match="telemetry.csv"):
        summarize(bad)
