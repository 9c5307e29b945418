#!/usr/bin/env python3
"""Reads Tandem exports back with pandas (pyarrow engine) and checks dtypes and row counts.

usage: check_export.py TRIAL.csv TRIAL.parquet ROWS DATASET_DIR DATASET_ROWS

ROWS is the recording's tick count, DATASET_ROWS the ticks of every recording under the
exported folder (read as one dataset with pandas.read_parquet(DIR)).
"""
import re
import sys

import pandas as pd
from pandas.api import types


def check_columns(df, where):
    assert df["tick"].dtype == "int64", (where, df["tick"].dtype)
    assert df["step"].dtype == "int64", (where, df["step"].dtype)
    for c in ["time", "x", "y", "z", "qw", "force_x", "torque_z", "alpha", "disagreement"]:
        assert df[c].dtype == "float64", (where, c, df[c].dtype)
    intents = [c for c in df.columns if re.match(r"intent_[0-9]+_", c)]
    assert intents, (where, "no intent column")
    for c in intents:
        assert df[c].dtype == "float64", (where, c, df[c].dtype)
    assert df["rejected"].dtype == "bool", (where, df["rejected"].dtype)
    assert df["goal_reached"].dtype == "bool", (where, df["goal_reached"].dtype)
    steps = df.groupby("recording")["tick"].diff().dropna()
    assert (steps > 0).all(), (where, "ticks increase within a recording")
    assert df["alpha"].between(0.0, 1.0).all(), (where, "alpha in [0, 1]")
    return intents


def main():
    csv_path, pq_path, rows, ds_dir, ds_rows = sys.argv[1:6]
    rows, ds_rows = int(rows), int(ds_rows)

    c = pd.read_csv(csv_path)
    assert len(c) == rows, ("csv rows", len(c), rows)
    check_columns(c, "csv")
    assert types.is_string_dtype(c["place"]) or c["place"].dtype == object, c["place"].dtype

    p = pd.read_parquet(pq_path)
    assert len(p) == rows, ("parquet rows", len(p), rows)
    intents = check_columns(p, "parquet")
    for col in ["recording", "participant", "condition", "place", "mode", "events"]:
        assert types.is_string_dtype(p[col]), (col, p[col].dtype)
    assert list(c.columns) == list(p.columns), "CSV and Parquet columns differ"
    # The same numbers through both formats (CSV floats are shortest round-trip text).
    for col in ["time", "x", "alpha", "force_x"] + intents[:3]:
        a, b = c[col].to_numpy(), p[col].to_numpy()
        same = (a == b) | (pd.isna(a) & pd.isna(b))
        assert same.all(), col
    probs = p[intents].sum(axis=1, min_count=1).dropna()
    assert ((probs - 1.0).abs() < 1e-6).all(), "intent probabilities of a tick sum to 1"

    ds = pd.read_parquet(ds_dir)
    assert len(ds) == ds_rows, ("dataset rows", len(ds), ds_rows)
    check_columns(ds, "dataset")
    assert types.is_string_dtype(ds["participant"]), ds["participant"].dtype
    assert sorted(ds["participant"].unique()) == ["P01", "P02"], ds["participant"].unique()
    # Typed study labels (nullable: a recording without them has nulls) and the status column.
    assert str(ds["practice"].dtype) in ("bool", "boolean", "object"), ds["practice"].dtype
    assert ds["trial"].dtype in ("float64", "Int64") or str(ds["trial"].dtype) == "Int64", ds["trial"].dtype
    assert types.is_string_dtype(ds["status"]), ds["status"].dtype
    per_recording = ds.groupby("recording")["status"].first().to_dict()
    assert per_recording["P01/01-guided.mcap"] == "finished", per_recording
    assert per_recording["P01/01-guided.redo-1.mcap"] == "redo", per_recording
    counted = list(ds[ds["status"] == "finished"]["recording"].unique())
    assert counted == ["P01/01-guided.mcap"], ("the redo is not counted", counted)
    assert set(ds["device"].unique()) == {"sim"}, ds["device"].unique()
    assert ds.groupby("recording").size().sum() == ds_rows

    print(f"export check: OK ({rows} rows, {len(p.columns)} columns, dataset {len(ds)} rows)")


if __name__ == "__main__":
    main()
