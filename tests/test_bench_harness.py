"""The benchmark table's target column: a limit on the median, or on a tail statistic."""

from drake_slide.app.bench.harness import BenchResult, format_table


def _result(**kwargs):
    base = dict(name="x.y", description="d", unit="s", median=1.0, p25=0.9, p75=1.2,
                baseline_name="b", baseline_median=2.0, baseline_p25=1.8, baseline_p75=2.2,
                limit=2.0, repeats=5)
    base.update(kwargs)
    return BenchResult(**base)


def test_a_limit_on_the_median():
    assert _result().passed is True
    assert _result(median=2.5).passed is False
    assert _result(limit=None).passed is None


def test_a_limit_on_the_p95_judges_the_p95_not_the_median():
    tail = _result(limit_statistic="p95", limit_value=2.23)
    assert tail.passed is False  # median 1.0 s is under the limit, the p95 is not
    assert _result(limit_statistic="p95", limit_value=1.9).passed is True
    assert _result(limit_statistic="p95", limit_value=None).passed is False
    row = format_table([tail]).splitlines()[2]
    assert "p95 <= 2 s" in row and row.rstrip().endswith("NO")
