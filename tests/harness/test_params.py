"""The fuzzy parameter file: exact round trip, atomic write, strict loader naming file and field."""

import json
from pathlib import Path

import numpy as np
import pytest

from coland.controllers.fuzzy import spec
from coland.records.params import (
    FORMAT,
    VERSION,
    ParamsError,
    default_params,
    load_params,
    save_params,
)


def _random_vectors(n: int, seed: int = 7) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return spec.LOWER + rng.random((n, len(spec.NAMES))) * (spec.UPPER - spec.LOWER)


# A fixed, round-numbered vector the text edits below rely on (independent of spec.DEFAULT).
FIXTURE = np.array([3.0, 3.0, 15.0, 0.6, 0.6, 3.0, 3.0, 6.0, 0.6, 0.6])


def _good_doc() -> dict:
    return {"format": FORMAT, "version": VERSION,
            "variables": {n: float(v) for n, v in zip(spec.NAMES, FIXTURE, strict=True)},
            "provenance": {"command": "test"}}


def test_default_params_is_a_copy_of_spec_default():
    x = default_params()
    assert np.array_equal(x, spec.DEFAULT), "default_params() equals spec.DEFAULT"
    x[0] = -1.0
    assert spec.DEFAULT[0] != -1.0, "changing the returned vector leaves spec.DEFAULT alone"


@pytest.mark.parametrize("x", [spec.DEFAULT, spec.LOWER, spec.UPPER, *_random_vectors(20)],
                         ids=["default", "lower", "upper", *(f"random{k}" for k in range(20))])
def test_save_load_round_trip_is_bit_exact(tmp_path: Path, x):
    path = tmp_path / "p.json"
    prov = {"command": "coland optimize", "budget": 1000, "seed": 3, "date_utc": "2026-01-01"}
    save_params(path, x, prov)
    y, got_prov = load_params(path)
    assert y.tobytes() == np.asarray(x, dtype=float).tobytes(), "save → load gives the same bits"
    assert got_prov == prov, "provenance comes back unchanged"


def test_file_layout_names_every_variable_in_spec_order(tmp_path: Path):
    path = tmp_path / "p.json"
    save_params(path, spec.DEFAULT)
    doc = json.loads(path.read_text())
    assert list(doc) == ["format", "version", "variables", "provenance"], \
        "top-level keys: format, version, variables, provenance"
    assert doc["format"] == "coland-fuzzy-params" and doc["version"] == 1, "format and version"
    assert list(doc["variables"]) == list(spec.NAMES), "variables are keyed by name, spec order"
    assert doc["provenance"] == {}, "no provenance given → empty object"


def test_save_is_atomic_and_replaces(tmp_path: Path):
    path = tmp_path / "p.json"
    save_params(path, spec.DEFAULT)
    x = _random_vectors(1)[0]
    save_params(path, x)
    assert load_params(path)[0].tobytes() == x.tobytes(), "a second save replaces the file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.json"], "no temporary file is left"


@pytest.mark.parametrize(("x", "mentions"), [
    (np.where(np.arange(10) == 2, 99.0, spec.DEFAULT), ["tvc_out_span_deg", "must lie in"]),
    (np.where(np.arange(10) == 9, np.nan, spec.DEFAULT), ["ele_out_sigma_ratio", "finite"]),
    (spec.DEFAULT[:9], ["expected 10", "(9,)"]),
], ids=["out-of-bounds", "nan", "wrong-length"])
def test_save_rejects_a_bad_vector_and_writes_nothing(tmp_path: Path, x, mentions):
    path = tmp_path / "p.json"
    with pytest.raises(ParamsError) as err:
        save_params(path, x)
    for word in mentions:
        assert word in str(err.value), f"the error names {word!r}: {err.value}"
    assert not path.exists(), "no file is written for a bad vector"


def test_save_rejects_nan_in_provenance_and_writes_nothing(tmp_path: Path):
    path = tmp_path / "p.json"
    with pytest.raises(ValueError, match="JSON compliant|Out of range"):
        save_params(path, spec.DEFAULT, {"budget": float("nan")})
    assert list(tmp_path.iterdir()) == [], "neither the file nor a temporary file exists"


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "bad.json"
    path.write_text(text)
    return path


def _doc_text(**changes) -> str:
    doc = _good_doc()
    for key, value in changes.items():
        if key.startswith("var_"):
            doc["variables"][key[4:]] = value
        else:
            doc[key] = value
    return json.dumps(doc)


def _without_variable(name: str) -> str:
    doc = _good_doc()
    del doc["variables"][name]
    return json.dumps(doc)


BAD = [
    ("not json {", ["bad.json", "not valid JSON"], "invalid-json"),
    ("[1, 2]", ["bad.json", "top level", "an array"], "top-level-array"),
    (_doc_text(format="something-else"), ["bad.json", "format", "coland-fuzzy-params"],
     "wrong-format"),
    (_doc_text(version=2), ["bad.json", "version", "expected 1"], "wrong-version"),
    (_doc_text(version=True), ["bad.json", "version"], "version-bool"),
    (_doc_text(colour="red"), ["bad.json", "colour", "unknown key"], "unknown-top-key"),
    (_doc_text(var_tvc_span=3.0), ["bad.json", "variables.tvc_span", "unknown variable"],
     "unknown-variable"),
    (_without_variable("ele_in2_span_deg"), ["bad.json", "variables.ele_in2_span_deg", "missing"],
     "missing-variable"),
    (_doc_text(var_tvc_in1_span_mps="3.0"),
     ["bad.json", "variables.tvc_in1_span_mps", "expected a number", "a string"], "string"),
    (_doc_text(var_tvc_in1_span_mps=True),
     ["bad.json", "variables.tvc_in1_span_mps", "expected a number", "a bool"], "bool"),
    (_doc_text(var_tvc_in1_span_mps=None),
     ["bad.json", "variables.tvc_in1_span_mps", "expected a number", "null"], "null"),
    (_doc_text().replace('"tvc_in1_span_mps": 3.0', '"tvc_in1_span_mps": NaN'),
     ["bad.json", "NaN", "finite"], "nan-literal"),
    (_doc_text().replace('"tvc_in1_span_mps": 3.0', '"tvc_in1_span_mps": -Infinity'),
     ["bad.json", "-Infinity", "finite"], "infinity-literal"),
    (_doc_text().replace('"tvc_in1_span_mps": 3.0', '"tvc_in1_span_mps": 1e400'),
     ["bad.json", "variables.tvc_in1_span_mps", "finite"], "overflowing-number"),
    (_doc_text(var_tvc_in1_span_mps=0.1),
     ["bad.json", "variables.tvc_in1_span_mps", "[0.5, 10.0]", "0.1"], "below-bounds"),
    (_doc_text(var_ele_out_span_deg=20.5),
     ["bad.json", "variables.ele_out_span_deg", "[1.0, 20.0]", "20.5"], "above-bounds"),
    (_doc_text().replace('"tvc_in2_span_deg": 3.0', '"tvc_in2_span_deg": 3.0, '
                                                    '"tvc_in2_span_deg": 4.0'),
     ["bad.json", "tvc_in2_span_deg", "duplicated"], "duplicated-key"),
    (_doc_text(provenance=[1]), ["bad.json", "provenance", "an object"], "provenance-not-object"),
    (_doc_text(variables=[1.0] * 10), ["bad.json", "variables", "an object"],
     "variables-not-object"),
]


@pytest.mark.parametrize(("text", "mentions"), [b[:2] for b in BAD], ids=[b[2] for b in BAD])
def test_load_rejects_bad_files_naming_file_and_field(tmp_path: Path, text, mentions):
    with pytest.raises(ParamsError) as err:
        load_params(_write(tmp_path, text))
    for word in mentions:
        assert word in str(err.value), f"the error names {word!r}: {err.value}"
    assert isinstance(err.value, ValueError), "ParamsError is a ValueError"


def test_load_rejects_missing_file_and_folder(tmp_path: Path):
    with pytest.raises(ParamsError, match="nosuch.json: no such parameter file"):
        load_params(tmp_path / "nosuch.json")
    with pytest.raises(ParamsError, match="is a folder"):
        load_params(tmp_path)


def test_load_accepts_integers_and_missing_provenance(tmp_path: Path):
    doc = _good_doc()
    del doc["provenance"]
    doc["variables"]["tvc_in1_span_mps"] = 3
    x, prov = load_params(_write(tmp_path, json.dumps(doc)))
    assert x.tobytes() == FIXTURE.tobytes(), "an integer 3 reads as 3.0"
    assert prov == {}, "absent provenance reads as an empty dict"


def test_the_default_controller_is_tuned2_with_its_gains_and_provenance():
    x, prov = load_params("tuned2")
    assert x.tobytes() == spec.DEFAULT.tobytes(), "the default controller is tuned2"
    assert not np.array_equal(x, spec.TUNED) and not np.array_equal(x, spec.HAND_TUNED)
    # the gains it was tuned with are the scenario schema's defaults, exactly
    from coland.harness.scenario import scenario_from_dict

    d = scenario_from_dict({"name": "t", "agents": [{"id": "A1", "altitude_m": 500.0}]}) \
        .to_dict()
    fields = prov["scenario_fields"]
    assert fields == spec.shipped_scenario_fields("tuned2") and len(fields) == 4
    for path, value in fields.items():
        node = d
        for key in path.split("."):
            node = node[key]
        assert node == value, f"schema default of {path}"
    # its problem and its choice are recorded: the command names the scenario versions
    assert "--scenario scenario1.v2 --scenario scenario2.v2" in prov["optimize_command"]
    assert "--lag-bound" in prov["optimize_command"] and "/" not in prov["optimisation_folder"]
    g, ref = prov["gate"], prov["hand_tuned_gate"]
    for sc in ("scenario1", "scenario2"):
        assert g[f"{sc}_J"] < 0.87 * ref[f"{sc}_J"], f"{sc}: 13 % cheaper than hand-tuned"
        assert g[f"{sc}_hdot_lag"] <= ref[f"{sc}_hdot_lag"], f"{sc}: and not lazier"
        assert g[f"{sc}_landed"] and g[f"{sc}_viol"] <= ref[f"{sc}_viol"]
    # what ships: the damper raised after campaigns, and that configuration's own gate values
    adj = prov["adjusted"]
    assert set(adj["fields"]) == {"controller.fuzzy.k_q_s"}
    assert fields["controller.fuzzy.k_q_s"] == adj["fields"]["controller.fuzzy.k_q_s"]["shipped"]
    for sc in ("scenario1", "scenario2"):
        assert adj["gate"][f"{sc}_J"] < 0.92 * ref[f"{sc}_J"], f"{sc}: 8 % cheaper, shipped"
        assert adj["gate"][f"{sc}_hdot_lag"] <= ref[f"{sc}_hdot_lag"], f"{sc}: not lazier"


def test_the_earlier_tuned_vector_keeps_its_provenance():
    x, prov = load_params("tuned")
    assert x.tobytes() == spec.TUNED.tobytes()
    assert spec.shipped_scenario_fields("tuned") == {}, "tuned flew the scenario's gains"
    assert not np.array_equal(x, spec.HAND_TUNED), "it replaced the hand-tuned vector"
    hand, _ = load_params("hand-tuned")
    assert hand.tobytes() == spec.HAND_TUNED.tobytes()
    for key in ("command", "optimize_command", "budget", "seed", "date_utc", "code",
                "optimised_at_commit", "gate", "hand_tuned_gate"):
        assert prov.get(key) not in (None, ""), f"the tuned file records its {key}"
    assert prov["budget"]["generations"] > 0 and prov["budget"]["n_evaluations"] > 0
    assert "/" not in prov["optimisation_folder"], "a folder name, not a path of this machine"
    g, ref = prov["gate"], prov["hand_tuned_gate"]
    assert g["scenario1_J"] < ref["scenario1_J"], "cheaper than the vector it replaced"
    assert g["scenario1_hdot_lag"] <= ref["scenario1_hdot_lag"] * 1.01, "and not lazier"


def test_a_file_of_a_shipped_name_wins_and_a_missing_one_lists_the_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    save_params(tmp_path / "tuned", FIXTURE)
    assert load_params("tuned")[0].tobytes() == FIXTURE.tobytes(), "the user's file wins"
    with pytest.raises(ParamsError, match=r"nosuch\.json: no such parameter file.*tuned"):
        load_params("nosuch.json")
