r"""A campaign's table and its other products, made from the run records.

The table holds one row per run of the spec, in its order, with the spec's conditions (as it
lists them now: a condition corrected since a run was fitted is shown corrected) and the columns
of :mod:`symfall.campaign.rows`: ``campaign.parquet`` (one Parquet file; the schema's metadata
``symfall.campaign`` is :data:`~symfall.campaign.spec.SCHEMA`) and ``campaign.csv`` (a header,
then one line a run; floats as Python's shortest round-trip repr, so the two read back to the
same numbers; an empty field is null).  ``models/NAME.json``: each fitted run's model file with
its iid mixture (``symfall simulate models/NAME.json …`` goes on from it).  The report:
:mod:`symfall.campaign.report`.
"""

from __future__ import annotations

import csv
import io
import json
from typing import Any, Mapping, Sequence

from .rows import clean_value, condition_column, table_columns
from .labels import file_label
from .spec import SCHEMA, CampaignSpec

__all__ = ["PRODUCTS", "table_rows", "parquet_bytes", "csv_bytes", "read_table",
           "write_products"]

#: The products' names and folders (what :func:`write_products` replaces).
PRODUCTS: tuple[str, ...] = ("campaign.parquet", "campaign.csv", "campaign.md", "campaign.html",
                             "figures/", "models/")


def table_rows(campaign: CampaignSpec,
               records: Mapping[str, Mapping]) -> tuple[list[dict], tuple]:
    """(the rows of the spec's runs that have a record, in the spec's order; the columns)."""
    columns = table_columns([dict(r.conditions) for r in campaign.runs])
    rows = []
    for run in campaign.runs:
        record = records.get(run.key)
        if record is None:
            continue
        row = dict(record["row"], name=run.name, data=run.data)
        row.update({condition_column(k): v for k, v in run.conditions})
        rows.append({name: clean_value(row.get(name), kind) for name, kind in columns})
    return rows, columns


def _arrow_schema(columns: Sequence[tuple[str, str]]):
    import pyarrow as pa

    types = {"str": pa.string(), "float": pa.float64(), "int": pa.int64(), "bool": pa.bool_()}
    return pa.schema([(name, types[kind]) for name, kind in columns],
                     metadata={"symfall.campaign": SCHEMA})


def parquet_bytes(rows: Sequence[Mapping], columns: Sequence[tuple[str, str]]) -> bytes:
    """The table as one Parquet file's bytes."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist(list(rows), schema=_arrow_schema(columns))
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def _field(value: Any, kind: str) -> str:
    if value is None:
        return ""
    if kind == "float":
        return repr(float(value))
    if kind == "bool":
        return "true" if value else "false"
    return str(value)


def csv_bytes(rows: Sequence[Mapping], columns: Sequence[tuple[str, str]]) -> bytes:
    """The table as CSV bytes (UTF-8)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([name for name, _ in columns])
    for row in rows:
        w.writerow([_field(row[name], kind) for name, kind in columns])
    return buf.getvalue().encode("utf-8")


def read_table(path):
    """A campaign's table as a pandas DataFrame (``campaign.parquet`` of the folder ``path``)."""
    import pandas as pd

    from ..errors import SymfallError
    from pathlib import Path

    p = Path(path)
    p = p / "campaign.parquet" if p.is_dir() else p
    if not p.is_file():
        raise SymfallError(f"no campaign table at {p}")
    try:
        return pd.read_parquet(p)
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types
        raise SymfallError(f"{p} is not a readable campaign table ({exc})") from None


def _model_files(campaign: CampaignSpec,
                 records: Mapping[str, Mapping]) -> dict[str, bytes]:
    out = {}
    for run in campaign.runs:
        model = (records.get(run.key) or {}).get("model")
        if model is not None:
            text = json.dumps(model, indent=2, allow_nan=False) + "\n"
            out[f"models/{file_label(run.name)}.json"] = text.encode("utf-8")
    return out


def write_products(folder, campaign: CampaignSpec, records: Mapping[str, Mapping],
                   client=None) -> list[dict]:
    """Rebuild the table, the models and the report in ``folder`` (a
    :class:`~symfall.campaign.folder.CampaignFolder`; the report's figures drawn on the Dask
    ``client``'s workers when one is given); returns the table's rows."""
    from .report import report_files

    rows, columns = table_rows(campaign, records)
    products = {"campaign.parquet": parquet_bytes(rows, columns),
                "campaign.csv": csv_bytes(rows, columns), **_model_files(campaign, records),
                **report_files(campaign, rows, client)}
    folder.write_products(products, PRODUCTS)
    return rows
