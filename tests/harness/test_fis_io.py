"""MATLAB .fis export/import (exact round trip, the sections readfis needs, the rule table),
malformed files, the JSON description, the FIS figures and the ``coland fis`` commands."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from coland.cli import main as cli
from coland.controllers.fuzzy import spec
from coland.records.fis_read import FisFormatError, from_fis_text, import_fis, read_fis
from coland.records.fis_write import export_fis, to_fis_text, to_json_document
from coland.records.params import load_params, save_params

COLAND = Path(sys.executable).parent / "coland"
SYSTEMS = {f.name: f for f in spec.SYSTEMS}


def _random_vectors(n: int, seed: int = 11) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return spec.LOWER + rng.random((n, len(spec.NAMES))) * (spec.UPPER - spec.LOWER)


def _block(fis: spec.FisDef, x: np.ndarray = spec.DEFAULT) -> np.ndarray:
    return spec.split(np.asarray(x, dtype=float)[None, :])[fis.name][0]


def _strip_comments(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if not line.startswith("%")) + "\n"


def _section(text: str, name: str) -> list[str]:
    """The non-blank lines of section [name]."""
    lines, inside = [], False
    for line in text.splitlines():
        if re.match(r"^\[\w+\]$", line):
            inside = line == f"[{name}]"
            continue
        if inside and line.strip():
            lines.append(line)
    return lines


def _edit_section(text: str, name: str, old: str, new: str) -> str:
    """Replace ``old`` by ``new`` in every line of section [name] only."""
    out, inside, hits = [], False, 0
    for line in text.splitlines():
        if re.match(r"^\[\w+\]$", line):
            inside = line == f"[{name}]"
        elif inside and old in line:
            line = line.replace(old, new)
            hits += 1
        out.append(line)
    assert hits, f"test setup: {old!r} occurs in [{name}]"
    return "\n".join(out) + "\n"


def _line_of(text: str, needle: str) -> int:
    for no, line in enumerate(text.splitlines(), start=1):
        if needle in line:
            return no
    raise AssertionError(f"test setup: {needle!r} is in the text")


# ------------------------------------------------------------------------------ round trip --

@pytest.mark.parametrize("x", [spec.DEFAULT, spec.LOWER, spec.UPPER],
                         ids=["default", "lower-bounds", "upper-bounds"])
def test_export_import_files_round_trip_bit_exact(tmp_path: Path, x):
    paths = export_fis(x, tmp_path / "out", "fis")
    assert [p.name for p in paths] == ["tvc.fis", "elevator.fis"], "one file per system"
    y = import_fis(paths)
    assert y.tobytes() == np.asarray(x, dtype=float).tobytes(), \
        "export → import gives the bit-identical 10-vector"


def test_text_round_trip_bit_exact_for_random_vectors():
    for x in _random_vectors(300):
        for fis in spec.SYSTEMS:
            b = _block(fis, x)
            got_fis, got = from_fis_text(to_fis_text(fis, b))
            assert got_fis is fis, f"Name='{fis.name}' identifies the {fis.name} system"
            assert got.tobytes() == b.tobytes(), f"{fis.name} block {b.tolist()} comes back bit " \
                                                 f"for bit, got {got.tolist()}"


def test_sigma_alone_does_not_determine_the_ratio_so_the_comment_is_needed():
    """Without the coland-param comment the sets (σ, centers) still come back bit for bit, but
    for some vectors the ratio does not: several doubles r give the same fl(r · spacing)."""
    differ = 0
    for x in _random_vectors(300):
        for fis in spec.SYSTEMS:
            b = _block(fis, x)
            _, got = from_fis_text(_strip_comments(to_fis_text(fis, b)))
            want_s, got_s = spec.sample(fis, b[None, :]), spec.sample(fis, got[None, :])
            for attr in ("sigma1", "sigma2", "sigmao", "centers1", "centers2", "centerso"):
                assert getattr(got_s, attr).tobytes() == getattr(want_s, attr).tobytes(), \
                    f"without the comment, the {attr} of the recovered block are bit-identical"
            assert np.all(np.abs(got - b) <= 4 * np.spacing(b)), \
                "without the comment, the ratios are within 4 ulp"
            differ += int(got.tobytes() != b.tobytes())
    assert differ > 0, "some ratios are not recoverable from σ alone (why the comment exists)"


def test_matlab_rewritten_file_with_15_digits_is_accepted_approximately():
    """writefis prints %.15g and drops comments; such a file still imports, to ~1e-14."""
    x = _random_vectors(1, seed=5)[0]
    b = _block(spec.TVC, x)
    text = _strip_comments(to_fis_text(spec.TVC, b))
    text = re.sub(r"-?\d+\.\d+(?:e[+-]?\d+)?", lambda m: format(float(m.group()), ".15g"), text)
    _, got = from_fis_text(text)
    np.testing.assert_allclose(got, b, rtol=1e-13, err_msg="15-digit file gives the block "
                                                          "to the precision it was printed")


def test_fis_text_numbers_are_the_sampled_sets_exactly():
    b = _block(spec.ELEVATOR, _random_vectors(1, seed=3)[0])
    text = to_fis_text(spec.ELEVATOR, b)
    s = spec.sample(spec.ELEVATOR, b[None, :])
    for section, centers, sigma in (("Input1", s.centers1[0], s.sigma1[0]),
                                    ("Input2", s.centers2[0], s.sigma2[0]),
                                    ("Output1", s.centerso[0], s.sigmao[0])):
        params = [re.search(r"\[(\S+) (\S+)\]$", line).groups()
                  for line in _section(text, section) if line.startswith("MF")]
        assert [float(p[0]) for p in params] == [sigma] * len(centers), \
            f"[{section}] every MF's sigma is the sampled σ exactly"
        assert [float(p[1]) for p in params] == list(centers), \
            f"[{section}] the MF centers are the sampled centers exactly"


# ------------------------------------------------------------------------ MATLAB structure --

def test_fis_text_has_the_sections_and_keys_readfis_needs():
    text = to_fis_text(spec.TVC, spec.DEFAULT[:5])
    headers = [line for line in text.splitlines() if re.match(r"^\[\w+\]$", line)]
    assert headers == ["[System]", "[Input1]", "[Input2]", "[Output1]", "[Rules]"], \
        "sections in readfis order"
    before = text.split("[System]")[0].splitlines()
    assert before and all(line.startswith("%") for line in before), \
        "only %-comment lines (skipped by readfis) precede [System]"
    assert _section(text, "System") == [
        "Name='tvc'", "Type='mamdani'", "Version=2.0", "NumInputs=2", "NumOutputs=1",
        "NumRules=49", "AndMethod='min'", "OrMethod='max'", "ImpMethod='min'",
        "AggMethod='max'", "DefuzzMethod='centroid'"], "[System] keys and values as writefis"
    for section, name, n, labels in (("Input1", "hdot_dev_mps", 7, spec.IN_LABELS),
                                     ("Input2", "gamma_dev_deg", 7, spec.IN_LABELS),
                                     ("Output1", "tvc_delta_deg", 13, spec.OUT_LABELS)):
        lines = _section(text, section)
        assert lines[:3] == [f"Name='{name}'", lines[1], f"NumMFs={n}"], \
            f"[{section}] starts Name, Range, NumMFs"
        assert re.match(r"^Range=\[-\S+ \S+\]$", lines[1]), f"[{section}] Range=[lo hi]"
        mfs = lines[3:]
        assert len(mfs) == n, f"[{section}] has {n} MF lines"
        for m, (line, label) in enumerate(zip(mfs, labels, strict=True)):
            assert re.match(rf"^MF{m + 1}='{label}':'gaussmf',\[\S+ \S+\]$", line), \
                f"[{section}] MF{m + 1} is MF{m + 1}='{label}':'gaussmf',[sigma center]: {line}"


def test_rule_lines_encode_the_diagonal_table_and_table1():
    text = to_fis_text(spec.TVC, spec.DEFAULT[:5])
    rules = _section(text, "Rules")
    assert len(rules) == 49, "49 rule lines"
    table = {}
    for line in rules:
        m = re.match(r"^(\d+) (\d+), (\d+) \(1\) : 1$", line)
        assert m, f"rule line in MATLAB syntax 'i j, o (1) : 1': {line!r}"
        i, j, o = (int(g) for g in m.groups())
        table[spec.IN_LABELS[i - 1], spec.IN_LABELS[j - 1]] = spec.OUT_LABELS[o - 1]
        assert o == i + j - 1, "1-based output index = i + j − 1 (output = in1 + in2 in −6…6)"
    assert len(table) == 49, "every pair of input sets has exactly one rule"
    for a, b, c in spec.TABLE1:
        assert table[a, b] == c, f"Table 1 rule: if ḣ is {a} and γ is {b} then U_TVC is {c}"


def test_to_fis_text_rejects_a_block_outside_the_bounds():
    b = spec.DEFAULT[:5].copy()
    b[3] = 2.0
    with pytest.raises(ValueError, match=r"tvc_in_sigma_ratio.*\[0.2, 1.5\]"):
        to_fis_text(spec.TVC, b)


# --------------------------------------------------------------------------- bad .fis files --

# a fixed, round-numbered TVC block the text edits below rely on (independent of spec.DEFAULT)
TVC_TEXT = to_fis_text(spec.TVC, np.array([3.0, 3.0, 15.0, 0.6, 0.6]))
PLAIN = _strip_comments(TVC_TEXT)  # as MATLAB's writefis would leave it

# (base text, old, new, words the error names, text whose line the error names or None)
MALFORMED = [
    (TVC_TEXT, "Name='tvc'", "Name='rudder'", ["[System] Name", "'rudder'"], "Name='rudder'",
     "unknown-name"),
    (TVC_TEXT, "Type='mamdani'", "Type='sugeno'", ["[System] Type", "'sugeno'"], "Type=",
     "sugeno"),
    (TVC_TEXT, "AndMethod='min'", "AndMethod='prod'", ["AndMethod", "'min'", "'prod'"],
     "AndMethod", "and-prod"),
    (TVC_TEXT, "DefuzzMethod='centroid'", "DefuzzMethod='mom'", ["DefuzzMethod", "'mom'"],
     "DefuzzMethod", "defuzz-mom"),
    (TVC_TEXT, "NumInputs=2", "NumInputs=3", ["NumInputs", "expected 2, got 3"], "NumInputs",
     "three-inputs"),
    (TVC_TEXT, "Version=2.0", "Version=1.0", ["Version", "2.0"], "Version", "version"),
    (TVC_TEXT, "NumOutputs=1\n", "", ["[System]: missing key NumOutputs"], "[System]",
     "missing-key"),
    (TVC_TEXT, "Version=2.0", "Version=2.0\nColour='red'", ["Colour", "unknown key"], "Colour",
     "unknown-key"),
    (TVC_TEXT, "[Output1]", "[Output2]", ["unknown section [Output2]"], "[Output2]",
     "unknown-section"),
    (TVC_TEXT, "NumMFs=13", "NumMFs=13\nNumMFs=13", ["NumMFs", "given twice"], None,
     "duplicated-key"),
    (TVC_TEXT, "Range=[-3.0 3.0]", "Range=[-3.0 2.0]", ["[Input1] Range", "symmetric"],
     "Range=[-3.0 2.0]", "asymmetric-range"),
    (TVC_TEXT, "Range=[-3.0 3.0]", "Range=[-3.0 nan]", ["[Input1] Range", "finite number",
                                                        "'nan'"], "nan]", "nan-range"),
    (TVC_TEXT, "NumMFs=7", "NumMFs=5", ["[Input1] NumMFs", "expected 7"], "NumMFs=5",
     "five-sets"),
    (TVC_TEXT, "MF2='NM':'gaussmf'", "MF2='NM':'trimf'", ["MF2", "'gaussmf'", "'trimf'"],
     "trimf", "trimf"),
    (TVC_TEXT, "MF2='NM'", "MF2='NX'", ["MF2", "label 'NM'", "'NX'"], "'NX'", "wrong-label"),
    (TVC_TEXT, "MF2='NM':'gaussmf',[0.6 -2.0]", "MF2='NM':'gaussmf',[0.6]",
     ["MF2", "[sigma center]"], "[0.6]", "one-parameter"),
    (TVC_TEXT, "MF3='NS':'gaussmf',[0.6 -1.0]", "MF3='NS':'gaussmf',[0.7 -1.0]",
     ["sigma 0.7", "differs from MF1", "one sigma per variable"], "[0.7 -1.0]",
     "two-sigmas"),
    (TVC_TEXT, "MF3='NS':'gaussmf',[0.6 -1.0]", "MF3='NS':'gaussmf',[0.6 -1.1]",
     ["[Input1] MF3", "-1.1", "disagree", "coland-param"], "-1.1]", "edited-center"),
    (PLAIN, "MF3='NS':'gaussmf',[0.6 -1.0]", "MF3='NS':'gaussmf',[0.6 -1.1]",
     ["[Input1] MF3", "-1.1", "evenly spaced"], "-1.1]", "uneven-center"),
    (TVC_TEXT, "1 1, 1 (1) : 1", "1 1, 2 (1) : 1", ["NB, NB -> N2XL", "expected NB",
                                                    "diagonal rule base"], "1 1, 2",
     "wrong-rule"),
    (TVC_TEXT, "1 1, 1 (1) : 1", "1 1, 1 (0.5) : 1", ["weight must be 1"], "(0.5)",
     "rule-weight"),
    (TVC_TEXT, "1 1, 1 (1) : 1", "1 1, 1 (1) : 2", ["connection must be 1 (AND)"], ": 2",
     "rule-or"),
    (TVC_TEXT, "1 1, 1 (1) : 1", "1 0, 1 (1) : 1", ["don't care"], "1 0, 1", "dont-care"),
    (TVC_TEXT, "1 1, 1 (1) : 1", "1 1 => 1", ["[Rules]", "'i j, o (1) : 1'"], "=>",
     "rule-syntax"),
    (TVC_TEXT, "1 2, 2 (1) : 1", "1 1, 1 (1) : 1", ["a second rule for NB, NB", "first on line"],
     None, "duplicated-rule"),
    (TVC_TEXT, "7 7, 13 (1) : 1\n", "", ["48 rules, expected 49", "PB, PB"], "[Rules]",
     "missing-rule"),
    (TVC_TEXT, "% coland-param tvc_in_sigma_ratio = 0.6", "% coland-param tvc_in_sigma_ratio = 0.7",
     ["[Input1] MF1", "disagree"], "MF1='NB'", "comment-disagrees"),
    (TVC_TEXT, "% coland-param tvc_in1_span_mps = 3.0", "% coland-param tvc_in1_span_mps = 4.0",
     ["[Input1] Range", "span 3.0", "4.0", "disagree"], "Range=", "comment-span-disagrees"),
    (TVC_TEXT, "% coland-param tvc_out_sigma_ratio = 0.6\n", "",
     ["tvc_out_sigma_ratio: missing", "all five"], "% coland-param", "comment-incomplete"),
    (TVC_TEXT, "% coland-param tvc_in_sigma_ratio", "% coland-param ele_in_sigma_ratio",
     ["ele_in_sigma_ratio", "not a parameter of the 'tvc' system"], "ele_in_sigma_ratio",
     "comment-other-system"),
    (TVC_TEXT, "tvc_in_sigma_ratio = 0.6", "tvc_in_sigma_ratio 0.6",
     ["expected '% coland-param <name> = <number>'"], "ratio 0.6", "comment-syntax"),
    (TVC_TEXT, "[System]", "garbage\n[System]", ["expected [System] first", "'garbage'"],
     "garbage", "text-before-system"),
]


@pytest.mark.parametrize(("base", "old", "new", "mentions", "line_of"),
                         [m[:5] for m in MALFORMED], ids=[m[5] for m in MALFORMED])
def test_malformed_fis_names_the_problem(base, old, new, mentions, line_of):
    assert old in base, f"test setup: {old!r} is in the text"
    text = base.replace(old, new, 1)
    with pytest.raises(FisFormatError) as err:
        from_fis_text(text, source="bad.fis")
    msg = str(err.value)
    assert msg.startswith("bad.fis: "), f"the error starts with the file name: {msg}"
    for word in mentions:
        assert word in msg, f"the error names {word!r}: {msg}"
    if line_of is not None:
        no = _line_of(text, line_of)
        assert f"line {no}:" in msg, f"the error names line {no} ({line_of!r}): {msg}"


def test_inputs_with_different_sigma_ratios_are_rejected():
    text = _edit_section(PLAIN, "Input2", ",[0.6 ", ",[0.9 ")
    with pytest.raises(FisFormatError, match=r"\[Input2\].*share one sigma ratio"):
        from_fis_text(text)


def test_recovered_ratio_outside_the_bounds_is_rejected():
    text = _edit_section(_edit_section(PLAIN, "Input1", ",[0.6 ", ",[3.0 "), "Input2", ",[0.6 ",
                         ",[3.0 ")
    with pytest.raises(FisFormatError, match=r"tvc_in_sigma_ratio = 3.0.*outside the bounds"):
        from_fis_text(text)


@pytest.mark.parametrize(("text", "mentions"), [
    ("", ["missing section [System]"]),
    (TVC_TEXT.split("[Rules]")[0], ["missing section [Rules]"]),
    (json.dumps(to_json_document(spec.TVC, spec.DEFAULT[:5])), ["line 1", "looks like JSON"]),
], ids=["empty", "no-rules-section", "json-file"])
def test_incomplete_or_foreign_text_is_rejected(text, mentions):
    with pytest.raises(FisFormatError) as err:
        from_fis_text(text)
    for word in mentions:
        assert word in str(err.value), f"the error names {word!r}: {err.value}"


def test_read_fis_missing_file(tmp_path: Path):
    with pytest.raises(FisFormatError, match="nosuch.fis: no such .fis file"):
        read_fis(tmp_path / "nosuch.fis")


# ------------------------------------------------------------------------------ import_fis --

def test_import_identifies_systems_by_name_not_file_name(tmp_path: Path):
    x = _random_vectors(1, seed=2)[0]
    tvc, ele = export_fis(x, tmp_path, "fis")
    a, b = tmp_path / "first.fis", tmp_path / "second.fis"
    a.write_text(ele.read_text())
    b.write_text(tvc.read_text())
    assert import_fis([a, b]).tobytes() == x.tobytes(), \
        "files named arbitrarily, elevator first, give the same vector"


def test_import_one_file_takes_the_other_system_from_base(tmp_path: Path):
    x = _random_vectors(1, seed=4)[0]
    tvc, _ = export_fis(x, tmp_path, "fis")
    got = import_fis([tvc], base=spec.DEFAULT)
    assert got[:5].tobytes() == x[:5].tobytes(), "the TVC block comes from the file"
    assert got[5:].tobytes() == spec.DEFAULT[5:].tobytes(), "the elevator block from base"
    with pytest.raises(FisFormatError, match="no 'elevator' system among"):
        import_fis([tvc])


def test_import_rejects_the_same_system_twice(tmp_path: Path):
    tvc, _ = export_fis(spec.DEFAULT, tmp_path, "fis")
    copy = tmp_path / "copy.fis"
    copy.write_text(tvc.read_text())
    with pytest.raises(FisFormatError, match="a second 'tvc' system"):
        import_fis([tvc, copy])


# ----------------------------------------------------------------------------- JSON export --

def test_json_export_is_the_full_description(tmp_path: Path):
    x = _random_vectors(1, seed=9)[0]
    paths = export_fis(x, tmp_path, "json")
    assert [p.name for p in paths] == ["tvc.json", "elevator.json"], "one JSON per system"
    for fis, path in zip(spec.SYSTEMS, paths, strict=True):
        doc = json.loads(path.read_text())
        b = _block(fis, x)
        assert doc["name"] == fis.name and doc["type"] == "mamdani", "name and type"
        names = spec.split(np.array([spec.NAMES], dtype=object))[fis.name][0].tolist()
        assert [p["name"] for p in doc["parameters"]] == names, \
            "the 5 parameter names of this system, in spec order"
        assert [p["value"] for p in doc["parameters"]] == b.tolist(), \
            "the 5 parameter values, exact (repr floats)"
        s = spec.sample(fis, b[None, :])
        variables = [*doc["inputs"], doc["output"]]
        assert [v["name"] for v in variables] == [*fis.inputs, fis.output], "variable names"
        for v, span, centers, sigma in zip(variables, b[:3],
                                           (s.centers1, s.centers2, s.centerso),
                                           (s.sigma1, s.sigma2, s.sigmao), strict=True):
            assert v["range"] == [-span, span], f"{v['name']}: range [-span, span]"
            assert [st["center"] for st in v["sets"]] == centers[0].tolist(), \
                f"{v['name']}: centers equal the sampled ones"
            assert {st["sigma"] for st in v["sets"]} == {float(sigma[0])}, \
                f"{v['name']}: one σ, the sampled one"
        assert len(doc["rules"]) == 49, "49 rules"
        rules = {(a, b_): c for a, b_, c in doc["rules"]}
        assert all(rules[a, b_] == c for a, b_, c in spec.TABLE1), "the rules contain Table 1"


def test_export_rejects_unknown_format_and_bad_vector(tmp_path: Path):
    with pytest.raises(ValueError, match="fmt: expected one of fis, json"):
        export_fis(spec.DEFAULT, tmp_path, "xml")
    with pytest.raises(ValueError, match="expected 10"):
        export_fis(spec.DEFAULT[:5], tmp_path, "fis")
    assert list(tmp_path.iterdir()) == [], "nothing is written for bad arguments"


# --------------------------------------------------------------------------------- figures --

def test_membership_figure_draws_the_sampled_sets():
    from coland.plots.fuzzy import membership_figure

    s = spec.sample(spec.TVC, spec.DEFAULT[None, :5])
    fig = membership_figure(s)
    axes = fig.axes
    assert len(axes) == 3, "one panel per variable (input 1, input 2, output)"
    for ax, mf, labels, unit in ((axes[0], s.mf1[0], spec.IN_LABELS, "[m/s]"),
                                 (axes[1], s.mf2[0], spec.IN_LABELS, "[deg]"),
                                 (axes[2], s.mfo[0], spec.OUT_LABELS, "[deg]")):
        lines = ax.get_lines()
        assert len(lines) == len(labels), f"{len(labels)} curves in the panel"
        for line, want in zip(lines, mf, strict=True):
            assert np.array_equal(line.get_ydata(), want), "curves are the sampled memberships"
        assert [t.get_text() for t in ax.texts] == list(labels), "sets labelled NB … PB"
        assert ax.get_xlabel().endswith(unit), f"x axis in {unit}: {ax.get_xlabel()}"
    with pytest.raises(IndexError, match="row 1 out of range"):
        membership_figure(s, row=1)


def test_control_surface_is_antisymmetric_and_uses_the_engine():
    engine = pytest.importorskip("coland.controllers.fuzzy.engine",
                                 reason="engine.py is being written in parallel")
    from coland.plots.fuzzy import control_surface, surface_figure

    b = _block(spec.TVC, _random_vectors(1, seed=1)[0])
    x1, x2, z = control_surface(spec.TVC, b, n=21)
    assert x1[0] == -b[0] and x1[-1] == b[0] and x2[-1] == b[1], "the grid spans the universes"
    # The sets are symmetric and the rule table odd (−i, −j → −(i + j)), so f(−x) = −f(x).
    np.testing.assert_allclose(z[::-1, ::-1], -z, atol=1e-9 * b[2],
                               err_msg="the surface is odd: f(-x1, -x2) = -f(x1, x2)")
    assert abs(z[10, 10]) <= 1e-12 * b[2], "zero output at zero deviations"
    s1 = spec.sample(spec.TVC, b[None, :])
    for i, j in ((3, 17), (20, 0), (8, 8)):
        one = engine.evaluate(s1, np.array([x1[i]]), np.array([x2[j]]))[0]
        assert z[j, i] == one, f"z[{j}, {i}] is engine.evaluate at (x1[{i}], x2[{j}])"
    fig = surface_figure(spec.TVC, b, n=21)
    assert len(fig.axes) == 2, "the surface panel and its colour bar"
    assert fig.axes[1].get_ylabel().endswith("[deg]"), "the colour bar is in deg"
    assert fig.axes[0].get_xlabel().endswith("[m/s]"), "input 1 axis in m/s"


# ------------------------------------------------------------------------------------- CLI --

def _coland(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        cli.entry(list(args))
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


@pytest.mark.parametrize(("args", "mentions"), [
    (("fis",), ["export", "import", "plot"]),
    (("fis", "export"), ["--params", "--format", "--out"]),
    (("fis", "import"), ["FILES", "--params", "--out"]),
    (("fis", "plot"), ["--params", "--out"]),
], ids=["fis", "export", "import", "plot"])
def test_fis_help(capsys, args, mentions):
    code, out, _ = _coland(capsys, *args, "--help")
    assert code == 0, f"coland {' '.join(args)} --help exits 0"
    for word in mentions:
        assert word in out, f"the help mentions {word}"


def test_cli_export_import_round_trip_is_exact(capsys, tmp_path: Path):
    x = _random_vectors(1, seed=21)[0]
    save_params(tmp_path / "in.json", x, {"command": "test"})
    code, out, _ = _coland(capsys, "fis", "export", "--params", str(tmp_path / "in.json"),
                           "--format", "fis", "--out", str(tmp_path / "fis"))
    assert code == 0, "export exits 0"
    assert out.split() == [str(tmp_path / "fis" / "tvc.fis"), str(tmp_path / "fis" /
                                                                  "elevator.fis")], \
        "export prints the written paths"
    code, out, err = _coland(capsys, "fis", "import", str(tmp_path / "fis" / "elevator.fis"),
                             str(tmp_path / "fis" / "tvc.fis"), "--out", str(tmp_path / "o.json"))
    assert code == 0 and err == "", "import of both files exits 0 without notes"
    y, prov = load_params(tmp_path / "o.json")
    assert y.tobytes() == x.tobytes(), "params → .fis → params is bit-exact through the CLI"
    assert prov["command"] == "coland fis import" and set(prov["sources"]) == {"tvc",
                                                                               "elevator"}, \
        "provenance records the command and the source of each system"


def test_cli_import_prints_and_notes_a_missing_system(capsys, tmp_path: Path):
    x = _random_vectors(1, seed=22)[0]
    tvc, _ = export_fis(x, tmp_path, "fis")
    code, out, err = _coland(capsys, "fis", "import", str(tvc))
    assert code == 0, "import of one file exits 0"
    doc = json.loads(out)
    assert doc["format"] == "coland-fuzzy-params", "without --out the parameter file is printed"
    got = np.array([doc["variables"][n] for n in spec.NAMES])
    assert got[:5].tobytes() == x[:5].tobytes(), "the TVC block comes from the file"
    assert got[5:].tobytes() == spec.DEFAULT[5:].tobytes(), "the elevator block is the default"
    assert "no elevator system" in err and "defaults" in err, "a note says where elevator is from"


def test_cli_export_json(capsys, tmp_path: Path):
    code, _, _ = _coland(capsys, "fis", "export", "--format", "json", "--out", str(tmp_path))
    assert code == 0, "JSON export exits 0"
    doc = json.loads((tmp_path / "elevator.json").read_text())
    assert [p["value"] for p in doc["parameters"]] == spec.DEFAULT[5:].tolist(), \
        "without --params the defaults are exported"


def test_cli_plot_writes_four_pngs(capsys, tmp_path: Path):
    pytest.importorskip("coland.controllers.fuzzy.engine",
                        reason="engine.py is being written in parallel")
    code, out, _ = _coland(capsys, "fis", "plot", "--out", str(tmp_path / "figs"))
    assert code == 0, "plot exits 0"
    names = sorted(Path(p).name for p in out.split())
    assert names == ["membership_elevator.png", "membership_tvc.png", "surface_elevator.png",
                     "surface_tvc.png"], "membership and surface figures of both systems"
    for n in names:
        assert (tmp_path / "figs" / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"{n} is a PNG"


def _bad_fis(t: Path) -> str:
    p = t / "bad.fis"
    p.write_text(TVC_TEXT.replace("NumMFs=7", "NumMFs=5", 1))
    return str(p)


def _bad_params(t: Path) -> str:
    p = t / "bad.json"
    p.write_text('{"format": "coland-fuzzy-params", "version": 1, "variables": {}}')
    return str(p)


def _a_file(t: Path) -> str:
    p = t / "afile"
    p.write_text("x")
    return str(p)


CLI_BAD = [
    (lambda t: ["fis", "import", _bad_fis(t)], ["bad.fis", "line", "NumMFs", "expected 7"],
     "malformed-fis"),
    (lambda t: ["fis", "import", str(t / "nosuch.fis")], ["nosuch.fis", "no such"],
     "missing-fis"),
    (lambda t: ["fis", "import", "a.fis", "b.fis", "c.fis"], ["expected one or two"],
     "three-files"),
    (lambda t: ["fis", "import"], ["Missing argument"], "no-files"),
    (lambda t: ["fis", "export", "--params", _bad_params(t), "--out", str(t / "o")],
     ["bad.json", "variables.tvc_in1_span_mps", "missing"], "bad-params"),
    (lambda t: ["fis", "export", "--format", "xml", "--out", str(t / "o")], ["--format", "xml"],
     "bad-format"),
    (lambda t: ["fis", "export"], ["--out"], "no-out"),
    (lambda t: ["fis", "export", "--out", _a_file(t)], ["afile", "not a folder"],
     "out-is-a-file"),
    (lambda t: ["fis", "plot", "--params", str(t / "nosuch.json"), "--out", str(t / "o")],
     ["nosuch.json", "no such parameter file"], "plot-missing-params"),
]


@pytest.mark.parametrize(("make_args", "mentions"), [c[:2] for c in CLI_BAD],
                         ids=[c[2] for c in CLI_BAD])
def test_cli_bad_input_is_one_line_exit_2(capsys, tmp_path: Path, make_args, mentions):
    code, out, err = _coland(capsys, *make_args(tmp_path))
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, f"bad input exits 2: {err}"
    assert len(lines) == 1 and lines[0].startswith("coland: error: "), \
        f"one error line: {err!r}"
    for word in mentions:
        assert word in lines[0], f"the error names {word!r}: {lines[0]}"
    assert not (tmp_path / "o").exists(), "nothing is written"


def test_cli_bad_fis_in_a_real_process_has_no_traceback(tmp_path: Path):
    res = subprocess.run([str(COLAND), "fis", "import", _bad_fis(tmp_path)], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120, check=False)
    assert res.returncode == 2, "the installed coland exits 2"
    assert "Traceback" not in res.stderr, "no traceback"
    assert len(res.stderr.strip().splitlines()) == 1, f"one stderr line: {res.stderr!r}"
