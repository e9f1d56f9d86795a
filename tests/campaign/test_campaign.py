"""A campaign on Dask: each row is what ``symfall fit``/``match``/``simulate`` give for that file
alone; the table (Parquet and CSV), the folder's rule, resuming, failures, the report."""

from __future__ import annotations

import csv
import io
import json
import math
import re
import shutil
from pathlib import Path

import pytest

from _campaigns import SMALL, spec_text
from symfall.campaign.driver import run_campaign
from symfall.campaign.folder import CampaignFolder, record_bytes
from symfall.campaign.products import read_table
from symfall.campaign.spec import load_spec
from symfall.cli import main
from symfall.ownership import temp_name

OK, INADMISSIBLE = "ball3.5mm-40mM.csv", "ball3mm-80mM.csv"
FILES = [OK, "ball2.5mm-60mM.csv", INADMISSIBLE]


@pytest.fixture(scope="module")
def done(example, client, tmp_path_factory):
    """A campaign over three of the example's series (one not admissible), run once."""
    d = tmp_path_factory.mktemp("campaign")
    for f in FILES:
        shutil.copy(example / f, d / f)
    (d / "c.toml").write_text(spec_text(FILES))
    result = run_campaign(d / "c.toml", d / "out", client=client, progress=False)
    return d, result


def _cli_numbers(data: Path, tmp: Path) -> dict:
    """What the commands give for one file alone: fit, match (iid, markov), simulate."""
    m, mk = tmp / "m.json", tmp / "mk.json"
    s = SMALL
    assert main(["-q", "fit", str(data), "-o", str(m), "--seed", str(s["seed"]),
                 "--replicates", str(s["replicates"]), "-q"]) == 0
    shutil.copy(m, mk)
    assert main(["match", "--model", str(m), "--family", "uniform", "--json"]) == 0
    assert main(["match", "--model", str(mk), "--family", "uniform", "--drive", "markov",
                 "--json"]) == 0
    out = {"model": json.loads(m.read_text()), "markov": json.loads(mk.read_text())}
    for name, path in (("iid", m), ("markov_stats", mk)):
        assert main(["simulate", str(path), "--steps", str(s["steps"]), "--seed",
                     str(s["seed"]), "--stats-only", "--json", "-o", str(tmp / "s.json")]) == 0
        out[name] = json.loads((tmp / "s.json").read_text())
    return out


def test_each_row_is_what_fit_match_and_simulate_give_for_its_file(done, tmp_path, capsys):
    d, _ = done
    row = read_table(d / "out").set_index("name").loc["ball3.5mm-40mM"]
    cli = _cli_numbers(d / OK, tmp_path)
    capsys.readouterr()
    model, p = cli["model"], cli["model"]["params"]
    same = pytest.approx

    def blank(x):
        return x is None or (isinstance(x, float) and math.isnan(x))

    for name in ("omega2", "c", "d", "k2", "lam", "epsilon", "vbar", "sigma2", "s"):
        assert (blank(p[name]) and blank(row[name])) or row[name] == same(p[name], rel=1e-12), \
            name
    for name in ("omega2", "c", "d", "k2", "lam", "epsilon", "s"):
        want = model["intervals"][name]
        got = [row[f"{name}_lo"], row[f"{name}_hi"]]
        assert (want is None and all(map(blank, got))) or got == same(want, rel=1e-12), name
    assert row["estimator"] == model["estimator"] == "likelihood"
    assert row["noise_sigma"] == same(model["tracking_noise"]["likelihood"]["sigma"], rel=1e-12)
    assert row["noise_sigma_band"] == same(model["tracking_noise"]["sigma"], rel=1e-12)
    paper = model["estimators"]["paper"]
    assert row["paper_omega2"] == same(paper["params"]["omega2"], rel=1e-12)
    assert row["paper_admissible"] == paper["admissible"]
    chain = model["parts"]["chain"]
    assert row["kappa"] == same(chain["kappa"], rel=1e-12)
    assert [row["kappa_lo"], row["kappa_hi"]] == same(chain["interval"], rel=1e-12)
    assert row["kappa_lo"] <= row["kappa"] <= row["kappa_hi"]
    assert bool(row["kappa_determined"]) is chain["determined"] is False  # 5 bursts in 6000
    assert row["kappa_why"] == chain["why"] and "uncensored bursts" in row["kappa_why"]
    assert row["threshold"] == model["parts"]["threshold"]
    assert row["epsilon_iid"] == same(model["mixture"]["epsilon"]["selected"], rel=1e-12)
    assert row["epsilon_markov"] == same(cli["markov"]["mixture"]["epsilon"]["selected"],
                                         rel=1e-12)
    for noise, stats in (("iid", cli["iid"]), ("markov", cli["markov_stats"])):
        for k in ("mean", "variance", "share_above", "excursion_rate_per_1000_steps", "w1"):
            assert row[f"{noise}_{k}"] == same(stats[k], rel=1e-12), (noise, k)
        assert row[f"{noise}_acf_1"] == same(stats["acf"][1], rel=1e-12)
    assert bool(row["admissible"]) and row["status"] == "ok"
    assert row["read"].endswith("6000 samples, dt 0.02 s")


def test_the_out_of_sample_columns_are_the_reports_section_8_for_the_file(done, tmp_path,
                                                                           capsys):
    """``oos_*`` are :func:`symfall.report.validation.validation_numbers` of the file alone (the
    fit ``symfall fit`` writes, the run's seed and burst runs): the held-out data's values, each
    model's mean prediction or distance, the verdict."""
    import math
    import warnings

    from symfall.campaign.bursts import VALIDATION_STATISTICS
    from symfall.model import load_model
    from symfall.report.validation import validation_numbers
    from symfall.series.reading import read_series

    d, _ = done
    row = read_table(d / "out").set_index("name").loc["ball3.5mm-40mM"]
    m = tmp_path / "m.json"
    assert main(["-q", "fit", str(d / OK), "-o", str(m), "--seed", str(SMALL["seed"]),
                 "--replicates", str(SMALL["replicates"])]) == 0
    capsys.readouterr()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        numbers = validation_numbers(read_series(d / OK), load_model(m), SMALL["seed"],
                                     SMALL["burst_runs"])
    rows = {r["statistic"]: r for r in numbers["rows"]}
    for statistic, stem, distance in VALIDATION_STATISTICS:
        r = rows[statistic]
        if not distance:
            got = row[f"oos_{stem}_data"]
            assert (r["data"] is None and (got is None or math.isnan(got))) or \
                got == pytest.approx(r["data"], rel=1e-12), stem
        for who in ("iid", "markov", "semi-markov"):  # semi-markov: None without sojourns
            want = (r.get(who) or {}).get("mean")
            got = row[f"oos_{stem}_{who.replace('-', '_')}"]
            blank = want is None or (isinstance(want, float) and math.isnan(want))
            assert (blank and (got is None or math.isnan(got))) or \
                got == pytest.approx(want, rel=1e-9), (stem, who)
        closer = row[f"oos_{stem}_closer"]  # an empty cell where no model is closer
        assert closer == r["closer"] or (r["closer"] is None and closer != closer), stem


def test_the_parquet_and_csv_tables_hold_one_row_a_run_with_the_same_numbers(done):
    d, result = done
    df = read_table(d / "out")
    assert list(df["name"]) == [Path(f).stem for f in FILES] == [r["name"] for r in result.rows]
    assert list(df["status"]) == ["ok", "ok", "ok"]  # the likelihood's model: always admissible
    with open(d / "out" / "campaign.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == list(df.columns)
    for got, want in zip(rows, df.to_dict("records")):
        for k in ("omega2", "omega2_lo", "kappa", "iid_w1", "concentration_mM"):
            w = want[k]
            assert (got[k] == "" and (w is None or w != w)) or float(got[k]) == w, k
    assert df["concentration_mM"].dtype.kind == "i" and df["fluid"].tolist() == ["CPyCl"] * 3
    bad = df.set_index("name").loc["ball3mm-80mM"]  # the paper's estimator is not admissible
    assert bad["admissible"] and bad["at_boundary"] and bad["p_contained"] < 0.05
    assert not bad["paper_admissible"] and bad["paper_omega2"] < 0
    assert "omega2" in bad["paper_reason"]


def test_the_folder_holds_a_manifest_the_records_the_models_and_the_report(done):
    d, _ = done
    out = d / "out"
    manifest = json.loads((out / ".symfall-manifest.json").read_text())
    assert manifest["kind"] == "symfall.campaign/1" and "pending" not in manifest
    on_disk = sorted(str(p.relative_to(out)) for p in out.rglob("*") if p.is_file())
    assert sorted(manifest["files"]) == sorted(x for x in on_disk if x != ".symfall-manifest.json")
    assert len([x for x in on_disk if x.startswith("runs/")]) == 3
    assert sorted(p.name for p in (out / "models").iterdir()) == \
        sorted(f.replace(".csv", ".json") for f in FILES)
    md = (out / "campaign.md").read_text()
    assert "## 4. Runs that failed or are not admissible\n\nNone: every run was fitted" in md
    runs = md.split("## 1. The runs")[1].split("## 2.")[0]
    rows = {line.split(" | ")[0].lstrip("| "): line.split(" | ") for line in runs.splitlines()
            if line.startswith("| ball")}
    kappa = rows["ball3.5mm-40mM"][-2]  # κ [lo, hi] †: κ like every other parameter
    assert re.fullmatch(r"-?[\d.e-]+ \[-?[\d.e-]+, -?[\d.e-]+\] †", kappa), kappa
    assert "* ball3.5mm-40mM: the data's parts (split at w = " in md
    assert "![Parameters against concentration_mM](figures/condition-concentration_mM.png)" in md
    assert "fluid" not in {p.stem.removeprefix("condition-") for p in (out / "figures").iterdir()}


def test_a_rerun_does_nothing_and_a_new_condition_spelling_only_relabels(done, client):
    d, _ = done
    out = d / "out"
    records = {p.name: p.read_bytes() for p in (out / "runs").iterdir()}
    again = run_campaign(d / "c.toml", out, client=client, progress=False)
    assert (again.ran, again.skipped) == (0, 3)
    (d / "c2.toml").write_text(spec_text(FILES).replace('"CPyCl"', '"CPyCl/NaSal"'))
    relabelled = run_campaign(d / "c2.toml", out, client=client, progress=False)
    assert relabelled.ran == 0 and {r["fluid"] for r in relabelled.rows} == {"CPyCl/NaSal"}
    assert {p.name: p.read_bytes() for p in (out / "runs").iterdir()} == records


def test_only_missing_and_failed_runs_run_again(example, client, tmp_path):
    for f in FILES[:2]:
        shutil.copy(example / f, tmp_path / f)
    (tmp_path / "broken.csv").write_text("t,v\n0,1\n0.02,nan\n")
    files = FILES[:1] + ["broken.csv"]
    text = spec_text(files[:1]) + '\n[[run]]\ndata = "broken.csv"\nball_mm = 1.0\n'
    (tmp_path / "c.toml").write_text(text)
    first = run_campaign(tmp_path / "c.toml", tmp_path / "out", client=client, progress=False)
    assert (first.ran, first.failed) == (2, 1)
    failed = next(r for r in first.rows if r["status"] == "failed")
    assert "nan" in failed["error"].lower() or "finite" in failed["error"].lower()
    assert "| broken | broken.csv | failed |" in (tmp_path / "out" / "campaign.md").read_text()
    (tmp_path / "c.toml").write_text(text + "\n" + spec_text(FILES[1:2]).split("\n\n", 1)[1])
    second = run_campaign(tmp_path / "c.toml", tmp_path / "out", client=client, progress=False)
    assert (second.ran, second.skipped, second.total) == (2, 1, 3)  # broken again, and the new
    assert len(list((tmp_path / "out" / "runs").iterdir())) == 3


def test_a_run_with_nan_statistics_and_a_failing_run_both_get_records(client, tmp_path):
    """The first 400 rows of the benchmark (NaN out-of-sample gap distances) and a file that
    cannot be fitted: the command finishes (exit 1), each run has its record, the report lists
    the failed one; a rerun retries the failed run once and keeps its reason."""
    from symfall.series.synthetic import benchmark_path

    lines = benchmark_path().read_text().splitlines()
    first = next(i for i, line in enumerate(lines) if line[:1].isdigit())
    (tmp_path / "short.csv").write_text("\n".join(lines[:first + 400]) + "\n")
    (tmp_path / "broken.csv").write_text("t,v\n0,1\n0.02,2\n")
    (tmp_path / "c.toml").write_text(spec_text([]) + '[[run]]\ndata = "short.csv"\n\n'
                                     '[[run]]\ndata = "broken.csv"\n')
    out = tmp_path / "out"
    first = run_campaign(tmp_path / "c.toml", out, client=client, progress=False)
    assert (first.ran, first.failed) == (2, 1)  # (the command's exit status 1: the next test)
    table = read_table(out).set_index("name")
    assert table.loc["short", "status"] == "ok" and table.loc["broken", "status"] == "failed"
    assert table.loc["short", ["oos_gaps_w1_iid"]].isna().all()
    assert "| broken | broken.csv | failed |" in (out / "campaign.md").read_text()
    why = table.loc["broken", "error"]
    again = run_campaign(tmp_path / "c.toml", out, client=client, progress=False)
    assert (again.ran, again.skipped, again.failed) == (1, 1, 1)
    assert read_table(out).set_index("name").loc["broken", "error"] == why


def test_the_command_exits_0_when_every_run_has_a_fitted_model(done, capsys):
    """Every run of the example has a model (the likelihood's, admissible on each file: the
    paper's estimator is not on ball3mm-80mM); a run without one makes the command exit 1
    (tests/campaign/test_campaign_interrupt.py and the faults' tests make such runs)."""
    d, _ = done
    assert main(["campaign", str(d / "c.toml"), "-o", str(d / "out")]) == 0
    err = capsys.readouterr().err
    assert "3 of 3 runs already in" in err and "have no fitted model" not in err
    assert main(["campaign", str(d / "c.toml"), "-o", str(d / "out"), "--dry-run"]) == 0
    assert "3 runs: 3 done" in capsys.readouterr().out


def test_symfall_campaign_returns_the_table_as_a_dataframe(done, client, tmp_path):
    import pandas as pd

    import symfall

    d, _ = done
    table = pd.DataFrame({"data": FILES, "ball_mm": [3.5, 2.5, 3.0],
                          "concentration_mM": [40, 60, 80]})
    camp = symfall.Campaign(table, base=d, defaults={"fluid": "CPyCl", **SMALL},
                            title="test campaign")
    df = camp.run(d / "out", client=client, progress=False)
    assert camp.result_.ran == 0  # the same runs as the spec's: nothing to do
    assert df.equals(read_table(d / "out"))


# ---- the folder rule ----------------------------------------------------------------------
def _copy_out(done, tmp_path) -> Path:
    d, _ = done
    shutil.copytree(d / "out", tmp_path / "out")
    return tmp_path / "out"


def test_a_folder_with_a_foreign_or_edited_file_is_refused(done, tmp_path, capsys):
    d, _ = done
    out = _copy_out(done, tmp_path)
    (out / "notes.txt").write_text("mine")
    assert main(["campaign", str(d / "c.toml"), "-o", str(out)]) == 2
    assert "notes.txt (not written by symfall)" in capsys.readouterr().err
    (out / "notes.txt").unlink()
    with open(out / "campaign.md", "a") as fh:
        fh.write("my comment\n")
    assert main(["campaign", str(d / "c.toml"), "-o", str(out)]) == 2
    assert "campaign.md (changed since symfall wrote it)" in capsys.readouterr().err
    report = tmp_path / "report"
    report.mkdir()
    (report / ".symfall-manifest.json").write_text('{"schema": "symfall.manifest/1", "files": {}}')
    assert main(["campaign", str(d / "c.toml"), "-o", str(report)]) == 2
    assert "a symfall folder of another kind" in capsys.readouterr().err


def test_a_record_written_before_a_kill_and_a_leftover_temporary_are_kept_and_cleaned(done,
                                                                                    tmp_path):
    out = _copy_out(done, tmp_path)
    manifest = json.loads((out / ".symfall-manifest.json").read_text())
    rel = next(k for k in manifest["files"] if k.startswith("runs/"))
    del manifest["files"][rel]  # the kill came between the record and the manifest
    (out / ".symfall-manifest.json").write_text(json.dumps(manifest))
    leftover = out / "runs" / temp_name("x.json")  # a sealed temporary of a killed writer
    leftover.write_text("{")
    with CampaignFolder(out) as folder:
        assert rel in folder.files and len(folder.records()) == 3
    assert not leftover.exists()
    record = json.loads((out / rel).read_text())
    record["row"]["omega2"] = 1.0  # an edited record no longer vouches for itself
    (out / rel).write_text(json.dumps(record))  # (the manifest still does not list it)
    with pytest.raises(Exception, match="not written by symfall"):
        CampaignFolder(out).open()


def test_a_run_recorded_by_a_symfall_of_other_columns_is_run_again(done, client, tmp_path):
    """A record without the columns' digest (as symfall wrote them before it existed, with
    fewer columns) is adopted, and its run made again: every row of the table then has the
    same columns (before, the new columns were silently empty for the old runs)."""
    import hashlib

    d, _ = done
    out = _copy_out(done, tmp_path)
    manifest = json.loads((out / ".symfall-manifest.json").read_text())
    rel = next(k for k in sorted(manifest["files"]) if k.startswith("runs/"))
    record = json.loads((out / rel).read_text())
    assert len(record["columns"]) == 16
    old = {"schema": record["schema"], "key": record["key"], "model": record["model"],
           "row": {k: v for k, v in record["row"].items() if not k.startswith("oos_")}}
    body = json.dumps({k: old[k] for k in ("key", "row", "model")}, sort_keys=True,
                      separators=(",", ":"), allow_nan=False)
    old["sha256"] = hashlib.sha256(body.encode("utf-8")).hexdigest()
    (out / rel).write_text(json.dumps(old))
    del manifest["files"][rel]  # (written by that symfall's own manifest: listed unlike this)
    (out / ".symfall-manifest.json").write_text(json.dumps(manifest))
    stream = io.StringIO()
    again = run_campaign(d / "c.toml", out, client=client, progress=stream)
    assert "1 run recorded by a symfall of other columns, run again" in stream.getvalue()
    assert (again.ran, again.skipped) == (1, 2)
    made = json.loads((out / rel).read_text())  # made again: the same numbers, every column
    volatile = ("wall_s", "worker", "finished_at")
    assert made["columns"] == record["columns"] and made["model"] == record["model"]
    assert {k: v for k, v in made["row"].items() if k not in volatile} == \
        {k: v for k, v in record["row"].items() if k not in volatile}
    from symfall.campaign.driver import stale_runs
    with CampaignFolder(out) as folder:
        assert stale_runs(load_spec(d / "c.toml"), folder.records()) == []


def test_two_campaigns_cannot_write_one_folder(done, tmp_path):
    out = _copy_out(done, tmp_path)
    with CampaignFolder(out):
        with pytest.raises(Exception, match="being written by another symfall campaign"):
            CampaignFolder(out).open()


def test_a_record_is_whole_and_names_its_key(tmp_path):
    key = "a" * 64
    data = record_bytes(key, {"status": "ok", "omega2": 0.1}, None)
    record = json.loads(data)
    assert record["key"] == key and record["schema"] == "symfall.campaign/1"
    assert len(record["sha256"]) == 64 and data.endswith(b"}\n")


def test_a_spec_whose_runs_were_dropped_keeps_their_records(done, client, tmp_path):
    out = _copy_out(done, tmp_path)
    d, _ = done
    (d / "one.toml").write_text(spec_text(FILES[:1]))
    result = run_campaign(d / "one.toml", out, client=client, progress=False)
    assert result.ran == 0 and len(result.rows) == 1
    assert len(list((out / "runs").iterdir())) == 3  # nothing a user had is lost
    assert len(read_table(out)) == 1 and load_spec(d / "one.toml").runs[0].name == "ball3.5mm-40mM"


# ---- the page, in a real browser ----------------------------------------------------------
def _chromium():
    """tests/report/_chromium.py, the headless Chromium the report's page is tested in."""
    import importlib.util
    import sys

    if "_chromium" not in sys.modules:
        path = Path(__file__).resolve().parents[1] / "report" / "_chromium.py"
        spec = importlib.util.spec_from_file_location("_chromium", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules["_chromium"] = module  # (its dataclasses look their module up there)
        spec.loader.exec_module(module)
    return sys.modules["_chromium"]


_PROBE = """JSON.stringify({
  images: Array.from(document.images).map(i => [i.alt, i.complete, i.naturalWidth,
                                                 i.naturalHeight, i.src.slice(0, 22)]),
  text: document.body.innerText, title: document.title,
  loaders: document.querySelectorAll('script,link,iframe,object,embed,video,audio').length,
  tables: document.querySelectorAll('table').length})"""


def test_campaign_html_renders_in_headless_chromium(done):
    chromium = _chromium()
    if chromium.chromium() is None:
        pytest.skip("no Chromium binary on this machine (Debian: apt-get install chromium)")
    d, _ = done
    url = (d / "out" / "campaign.html").resolve().as_uri()
    page = chromium.render(url, _PROBE, width=1200, height=1600)
    seen = json.loads(page.value)
    figures = sorted((d / "out" / "figures").iterdir())
    assert len(seen["images"]) == len(figures) == 2  # ball_mm and concentration_mM vary
    for alt, complete, width, height, src in seen["images"]:
        assert complete and width > 600 and height > 300 and src == "data:image/png;base64,", alt
    assert page.requests[0] == url and all(u.startswith("data:") for u in page.requests[1:])
    assert page.failed == [] and seen["loaders"] == 0 and seen["tables"] == 2  # (no failed run)
    assert seen["title"] == "symfall campaign: test campaign"
    assert "Runs that failed or are not admissible" in seen["text"]
    assert "None: every run was fitted, matched and simulated." in seen["text"], seen["text"]
