"""Telemetry schema, sink and CSV round trip."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from coland.controllers.energy import EnergyManager
from coland.controllers.fuzzy.allocator import FuzzyAllocator
from coland.harness.telemetry import COLUMNS, MEASURED_COLUMNS, UNITS, TelemetryLog
from coland.records.telemetry_csv import TelemetryError, read_telemetry, write_csv

SPEC_COLUMNS = (
    "tick,time_s,agent,x_m,y_m,h_m,speed_mps,alpha_deg,alpha_trim_deg,gamma_deg,theta_deg,"
    "phi_deg,psi_deg,q_degps,hdot_mps,nz_g,elevator_deg,elevator_trim_deg,tvc_deg,throttle,"
    "thrust_n,h_ref_m,hdot_ref_mps,h_cons_m,wow,"
    "J1_cum,J2_cum,status"
).split(",")
VALUE_COLUMNS = [c for c in COLUMNS if c not in ("tick", "time_s", "agent", "status")]


def _values(n: int, rng: np.random.Generator, extra: tuple[str, ...] = ()) -> dict:
    vals = {c: rng.standard_normal(n) for c in VALUE_COLUMNS if c != "wow"}
    vals["wow"] = rng.integers(0, 2, n)
    vals.update({c: rng.standard_normal(n) for c in extra})
    return vals


def _nasty_floats(n: int, rng: np.random.Generator) -> np.ndarray:
    """Random floats over the whole exponent range, a quarter replaced by special values."""
    x = rng.standard_normal(n) * 10.0 ** rng.integers(-307, 307, n)
    special = np.array([np.nan, np.inf, -np.inf, -0.0, 5e-324, -1.7976931348623157e308, 0.1, 1 / 3])
    swap = rng.random(n) < 0.25
    x[swap] = rng.choice(special, swap.sum())
    return x


def _random_log(rng: np.random.Generator, extra: tuple[str, ...] = ()) -> TelemetryLog:
    ids = ["lead", "nan", "NA", "wing,2"]  # ids that naive CSV parsing would mangle
    log = TelemetryLog(ids, extra_columns=extra)
    for tick in range(40):
        agents = np.arange(len(ids)) if tick < 30 else np.array([0, 2])
        vals = _values(agents.size, rng, extra)
        for c in vals:
            if c != "wow":
                vals[c] = _nasty_floats(agents.size, rng) if tick else vals[c]
        status = ["flying"] * agents.size if tick < 39 else ["landed", "crashed: obstacle"]
        log.append(tick, tick * 0.05, agents, vals, status)
    return log


def _bits_equal(a: np.ndarray, b: np.ndarray) -> bool:
    return np.array_equal(a.view(np.int64), b.view(np.int64))


def test_columns_are_the_specified_schema_in_order():
    assert list(COLUMNS) == SPEC_COLUMNS, "COLUMNS must match the documented order exactly"


def test_every_column_has_a_unit_description_with_brackets():
    # the shipped components that declare columns
    declared = set(FuzzyAllocator.TELEMETRY) | set(EnergyManager.TELEMETRY)
    assert set(UNITS) == set(COLUMNS) | declared | set(MEASURED_COLUMNS), (
        "UNITS must describe exactly the core columns, the columns components declare and the "
        "measured signals")
    no_unit = [c for c, text in UNITS.items() if "[" not in text]
    assert not no_unit, f"descriptions without a [unit]: {no_unit}"


def test_to_frame_rows_in_append_order_with_agent_ids_and_dtypes():
    log = TelemetryLog(["a", "b"])
    rng = np.random.default_rng(1)
    v0, v1 = _values(2, rng), _values(1, rng)
    log.append(0, 0.0, np.array([0, 1]), v0, ["flying", "flying"])
    log.append(1, 0.05, np.array([1]), v1, ["landed"])
    df = log.to_frame()
    assert len(log) == 3, "len() counts rows, not ticks"
    assert list(df.columns) == list(COLUMNS), "frame columns in schema order"
    assert df["tick"].tolist() == [0, 0, 1], "tick per row in append order"
    assert df["time_s"].tolist() == [0.0, 0.0, 0.05], "time_s repeated for each agent of a tick"
    assert df["agent"].tolist() == ["a", "b", "b"], "agent indices mapped to ids"
    assert df["status"].tolist() == ["flying", "flying", "landed"], "status per row"
    assert df["x_m"].tolist() == [*v0["x_m"], *v1["x_m"]], "values aligned with agents"
    assert df["tick"].dtype == np.int64 and df["wow"].dtype == np.int64, "int columns are int64"
    floats = [c for c in COLUMNS if c not in ("tick", "wow", "agent", "status")]
    assert all(df[c].dtype == np.float64 for c in floats), "all other numeric columns float64"


def test_extra_columns_sit_between_J2_cum_and_status():
    log = TelemetryLog(["a"], extra_columns=("mu_tvc", "mu_ele"))
    log.append(
        0,
        0.0,
        np.array([0]),
        _values(1, np.random.default_rng(2), ("mu_tvc", "mu_ele")),
        ["flying"],
    )
    cols = list(log.to_frame().columns)
    assert cols[-4:] == ["J2_cum", "mu_tvc", "mu_ele", "status"], f"extra columns placed: {cols}"


def test_append_copies_so_later_buffer_writes_do_not_change_the_log():
    log = TelemetryLog(["a"])
    vals = _values(1, np.random.default_rng(3))
    vals["h_m"] = np.array([100.0])
    log.append(0, 0.0, np.array([0]), vals, ["flying"])
    vals["h_m"][0] = -1.0
    assert log.to_frame()["h_m"].tolist() == [100.0], "the log must own a copy of each array"


def test_append_names_missing_and_unknown_keys():
    log = TelemetryLog(["a"])
    vals = _values(1, np.random.default_rng(4))
    del vals["nz_g"]
    vals["bogus"] = np.zeros(1)
    with pytest.raises(ValueError, match=r"nz_g.*bogus") as err:
        log.append(0, 0.0, np.array([0]), vals, ["flying"])
    assert "missing" in str(err.value) and "unknown" in str(err.value), "says which is which"
    assert len(log) == 0, "a rejected append logs nothing"


def test_append_rejects_misaligned_lengths_and_bad_indices():
    log = TelemetryLog(["a", "b"])
    vals = _values(2, np.random.default_rng(5))
    with pytest.raises(ValueError, match="speed_mps"):
        log.append(0, 0.0, np.array([0, 1]), {**vals, "speed_mps": np.zeros(3)}, ["f", "f"])
    with pytest.raises(ValueError, match="status"):
        log.append(0, 0.0, np.array([0, 1]), vals, ["flying"])
    with pytest.raises(ValueError, match="agent indices"):
        log.append(0, 0.0, np.array([0, 2]), vals, ["f", "f"])
    with pytest.raises(ValueError, match="wow"):
        log.append(0, 0.0, np.array([0, 1]), {**vals, "wow": np.array([0.5, 1.0])}, ["f", "f"])
    assert len(log) == 0, "rejected appends log nothing"


def test_constructor_rejects_duplicate_ids_and_clashing_extra_columns():
    with pytest.raises(ValueError, match="unique"):
        TelemetryLog(["a", "a"])
    with pytest.raises(ValueError, match="h_m"):
        TelemetryLog(["a"], extra_columns=("h_m",))


def test_csv_round_trip_is_bit_exact_including_nan_inf_and_signed_zero(tmp_path: Path):
    df = _random_log(np.random.default_rng(6), extra=("mu_tvc",)).to_frame()
    path = tmp_path / "telemetry.csv"
    write_csv(df, path)
    back = read_telemetry(path)
    pd.testing.assert_frame_equal(back, df, check_exact=True)
    floats = [c for c in df.columns if df[c].dtype == np.float64]
    not_exact = [c for c in floats if not _bits_equal(back[c].to_numpy(), df[c].to_numpy())]
    assert not not_exact, f"float64 bits changed in {not_exact}"
    data = df[floats].to_numpy()
    assert np.isnan(data).any() and np.isinf(data).any(), "test data must contain NaN and inf"
    assert (np.abs(data) < 1e-300).any() and (np.abs(data) > 1e300).any(), "tiny and huge"


def test_csv_bytes_are_deterministic_with_header_and_lf(tmp_path: Path):
    df = _random_log(np.random.default_rng(7)).to_frame()
    first, second, third = (tmp_path / f"{k}.csv" for k in "abc")
    write_csv(df, first)
    write_csv(df.copy(), second)
    write_csv(read_telemetry(first), third)
    raw = first.read_bytes()
    assert raw == second.read_bytes(), "same frame must give the same bytes"
    assert raw == third.read_bytes(), "write -> read -> write must give the same bytes"
    assert b"\r" not in raw, "lines end in \\n only"
    assert raw.split(b"\n", 1)[0].decode() == ",".join(COLUMNS), "header line is the schema"


def test_write_csv_puts_columns_in_canonical_order(tmp_path: Path):
    df = _random_log(np.random.default_rng(8), extra=("mu",)).to_frame()
    shuffled = df[["status", "mu", *reversed(COLUMNS[:-1])]]
    write_csv(shuffled, tmp_path / "t.csv")
    back = read_telemetry(tmp_path / "t.csv")
    pd.testing.assert_frame_equal(back, df, check_exact=True)


def test_empty_log_round_trips_with_dtypes(tmp_path: Path):
    df = TelemetryLog(["a"]).to_frame()
    write_csv(df, tmp_path / "empty.csv")
    pd.testing.assert_frame_equal(read_telemetry(tmp_path / "empty.csv"), df, check_exact=True)


def test_missing_column_error_names_file_and_columns(tmp_path: Path):
    df = _random_log(np.random.default_rng(9)).to_frame()
    path = tmp_path / "broken_run.csv"
    df.drop(columns=["nz_g", "wow"]).to_csv(path, index=False)
    with pytest.raises(TelemetryError) as err:
        read_telemetry(path)
    msg = str(err.value)
    assert "broken_run.csv" in msg, f"message names the file: {msg}"
    assert "nz_g" in msg and "wow" in msg, f"message names the missing columns: {msg}"
    assert isinstance(err.value, ValueError), "TelemetryError is a ValueError"


def test_unparseable_values_and_empty_file_raise_telemetry_error(tmp_path: Path):
    df = _random_log(np.random.default_rng(10)).to_frame()
    bad_tick = tmp_path / "bad_tick.csv"
    write_csv(df, bad_tick)
    text = bad_tick.read_text().splitlines()
    text[1] = "0.5" + text[1][1:]  # first row's tick "0" -> "0.5"
    bad_tick.write_text("\n".join(text) + "\n")
    with pytest.raises(TelemetryError, match=r"bad_tick\.csv.*'tick'"):
        read_telemetry(bad_tick)
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(TelemetryError, match=r"empty\.csv.*header"):
        read_telemetry(empty)
