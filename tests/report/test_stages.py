"""The report's stages hand each other frozen records (symfall.report.stages), each made whole by
its stage: none can be filled in afterwards, and report.json is made of them alone."""

from __future__ import annotations

import dataclasses

import pytest

from symfall.report import stages


@pytest.mark.parametrize("record", [stages.FittedSeries, stages.Superpositions, stages.Drawn,
                                    stages.ReportSettings])
def test_every_stage_record_is_frozen(record):
    fields = {f.name: None for f in dataclasses.fields(record)}
    made = record(**fields)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(made, next(iter(fields)), 1)


def test_report_json_is_the_records_of_the_stages(small_report, small_settings):
    """report_result of the stages' records, rebuilt from the fit and the superpositions
    again, gives the shared report's numbers (the refit and statistics taken from it)."""
    from symfall.report.fitting import fit_options, read_and_fit
    from symfall.report.pipeline import _superpose
    from symfall.report.progress import Progress
    from symfall.report.results import fill_data_matching, jsonable, matching_rows, report_result
    from symfall.report.settings import series_keywords

    _, result = small_report
    step = Progress(total=5, enabled=False)
    s = small_settings
    fitted = read_and_fit(step, None, fit_options(None, s["seed"], s["replicates"]),
                          series_keywords(time_col=None, velocity_col=None, group_col=None,
                                          max_gap=None, extra=None))
    built = _superpose(step, fitted, None)
    drawn = stages.Drawn(files=result["figures"], skipped=result["skipped_figures"],
                         data_stats=result["patterns"]["data"],
                         sims=result["patterns"]["simulations"], bursts=result["bursts"],
                         refit=result["refit"], figure_data=result["figure_data"])
    settings = stages.ReportSettings(seed=s["seed"], stats_steps=s["stats_steps"],
                                     stats_runs=s["stats_runs"], exported_c=True)
    matching = matching_rows()
    fill_data_matching(matching, built.models)
    again = jsonable(report_result(fitted, built, drawn, settings, matching))
    want = jsonable({k: v for k, v in result.items() if k != "seconds"})
    assert again == want
