"""Scenario files: shipped ones match the paper; bad input fails naming the file and the field."""

import dataclasses
from pathlib import Path

import pytest
from scenario_support import assert_bad_file

from coland.harness.scenario import (
    AgentIC,
    Scenario,
    ScenarioError,
    load_scenario,
    resolve_shipped,
    scenario_from_dict,
    shipped_names,
    shipped_version,
)

TABLE4_ALTITUDES_M = {"A1": 560.0, "A2": 460.0, "A3": 510.0}

AGENT_A1 = '[[agents]]\nid = "A1"\naltitude_m = 560.0\n'


def _doc(top: str = 'name = "t"\nduration_s = 10.0\n', tables: str = "",
         agent2: str = 'id = "A2"\naltitude_m = 460.0\n') -> str:
    """A small valid scenario (two agents); each argument replaces one part of it."""
    return f"{top}\n{tables}\n{AGENT_A1}\n[[agents]]\n{agent2}"


# (case id, TOML text, dotted field the message must name, what the message must say)
BAD_FILES = [
    ("unknown-top-key", _doc(top='name = "t"\ncolour = "red"\n'), "colour", "unknown key"),
    ("unknown-nested-key", _doc(tables='[controller]\nlongitudinal = "pid"\n'
                                       "[controller.pid]\nk_hh = 0.1\n"),
     "controller.pid.k_hh", "unknown key"),
    ("table-of-a-controller-not-flown", _doc(tables="[controller.pid]\nk_h_degpm = 0.1\n"),
     "controller.pid", "has no effect: longitudinal is 'fuzzy'"),
    ("graph-in-leader-follower", _doc(tables='[coordination]\nmode = "leader_follower"\n'
                                             'graph = "ring"\n'),
     "coordination.graph", "has no effect in mode 'leader_follower'"),
    ("gain-of-another-law", _doc(tables="[coordination]\nlambda1_ps2 = 2.0\n"),
     "coordination.lambda1_ps2", "has no effect in mode 'consensus'"),
    ("unknown-agent-key", _doc(agent2='id = "A2"\naltitude_m = 460.0\nalt = 5.0\n'),
     "agents[1].alt", "unknown key"),
    ("string-for-number", _doc(agent2='id = "A2"\naltitude_m = "460"\n'),
     "agents[1].altitude_m", "expected a number"),
    ("float-for-int", _doc(top='name = "t"\nrate_hz = 120.0\n'), "rate_hz",
     "expected an integer"),
    ("bool-for-number", _doc(top='name = "t"\nduration_s = true\n'), "duration_s",
     "expected a number"),
    ("table-for-number", _doc(top='name = "t"\n', tables="[duration_s]\nx = 1\n"), "duration_s",
     "expected a number"),
    ("negative-altitude", _doc(agent2='id = "A2"\naltitude_m = -5.0\n'),
     "agents[1].altitude_m", "must be > 0"),
    ("zero-altitude", _doc(agent2='id = "A2"\naltitude_m = 0.0\n'),
     "agents[1].altitude_m", "must be > 0"),
    ("nan-altitude", _doc(agent2='id = "A2"\naltitude_m = nan\n'),
     "agents[1].altitude_m", "finite"),
    ("minus-inf-altitude", _doc(agent2='id = "A2"\naltitude_m = -inf\n'),
     "agents[1].altitude_m", "finite"),
    ("inf-duration", _doc(top='name = "t"\nduration_s = inf\n'), "duration_s", "finite"),
    ("nan-nested-gain", _doc(tables="[controller.autothrottle]\nkp_per_mps = nan\n"),
     "controller.autothrottle.kp_per_mps", "finite"),
    ("missing-name", _doc(top="duration_s = 10.0\n"), "name", "required key is missing"),
    ("missing-agent-id", _doc(agent2="altitude_m = 460.0\n"), "agents[1].id",
     "required key is missing"),
    ("missing-altitude", _doc(agent2='id = "A2"\n'), "agents[1].altitude_m",
     "required key is missing"),
    ("duplicate-agent-id", _doc(agent2='id = "A1"\naltitude_m = 460.0\n'), "agents[1].id",
     "duplicate id"),
    ("empty-agents", 'name = "t"\nagents = []\n', "agents", "at least one agent"),
    ("no-agents-key", 'name = "t"\n', "agents", "required key is missing"),
    ("unknown-controller", _doc(tables='[controller]\nlongitudinal = "nosuch"\n'),
     "controller.longitudinal", "must be one of pid"),
    ("rate-divisor-not-dividing", _doc(tables="[controller]\nrate_divisor = 7\n"),
     "controller.rate_divisor", "does not divide rate_hz 120"),
    ("log-divisor-not-dividing", _doc(top='name = "t"\nlog_divisor = 7\n'), "log_divisor",
     "does not divide rate_hz 120"),
    ("obstacle-not-a-table", _doc(top='name = "t"\nobstacle = 5\n'), "obstacle",
     "expected a table"),
    ("aero-scale-not-a-table", _doc(top='name = "t"\naero_scale = 1.1\n'), "aero_scale",
     "expected a table"),
    ("aero-scale-string", _doc(top='name = "t"\naero_scale = { Cm0 = "big" }\n'),
     "aero_scale.Cm0", "expected a number"),
    ("aero-scale-unknown-coefficient", _doc(top='name = "t"\naero_scale = { Cmx = 1.1 }\n'),
     "aero_scale.Cmx", "is not a coefficient of aerosonde_tvc"),
    ("dispersion-entry-not-a-table", _doc(tables='[dispersion]\n"agents.x_m" = [1, 2]\n'),
     'dispersion."agents.x_m"', "expected a table"),
]


@pytest.mark.parametrize("name", shipped_names())
def test_shipped_scenarios_load_with_consistent_time_base(name):
    sc = load_scenario(name)
    assert sc.name == name.split(".v")[0], "a shipped scenario's name is its file name"
    assert sc.dt_s == 1.0 / sc.rate_hz, "dt_s is 1 / rate_hz"
    # the paper's 320 s; its campaigns fly 400 s (a headwind slows the approach)
    duration = 320 if name.split(".v")[0] in ("scenario1", "scenario2") else 400
    assert sc.n_ticks == round(sc.duration_s * sc.rate_hz) == duration * 120, \
        f"{duration} s at 120 Hz"
    assert abs(sc.n_ticks * sc.dt_s - sc.duration_s) <= sc.dt_s / 2, "n_ticks spans duration_s"
    assert sc.rate_hz % sc.controller.rate_divisor == 0, "controller rate divides base rate"
    assert sc.rate_hz % sc.log_divisor == 0, "log rate divides base rate"


@pytest.mark.parametrize("name", shipped_names())
def test_shipped_agents_match_table4(name):
    sc = load_scenario(name)
    assert {a.id: a.altitude_m for a in sc.agents} == TABLE4_ALTITUDES_M, "Table 4 altitudes"
    assert sc.agent_ids == ("A1", "A2", "A3"), "agents in file order, keyed by id"
    for a in sc.agents:
        assert a.speed_mps == 46.0, f"{a.id}: V = 46 m/s"
        assert a.alpha_deg == 8.2, f"{a.id}: alpha = 8.2 deg"
        assert a.theta_deg == 5.2, f"{a.id}: theta = 5.2 deg"
        assert abs(a.gamma_deg - (-3.0)) <= 1e-12, f"{a.id}: gamma = theta - alpha = -3 deg"
        zeros = (a.beta_deg, a.phi_deg, a.psi_deg, a.p_degps, a.q_degps, a.r_degps, a.x_m)
        assert zeros == (0.0,) * 7, f"{a.id}: beta = phi = psi = p = q = r = 0, x = 0"
    lanes = [a.lane_offset_m for a in sc.agents]
    assert len(set(lanes)) == len(lanes), "each agent flies its own lane (distinct offsets)"


def test_scenario1_has_no_obstacle_and_scenario2_has_table5_obstacle():
    assert load_scenario("scenario1").obstacle is None, "scenario 1 has no ground obstacle"
    ob = load_scenario("scenario2").obstacle
    assert ob is not None, "scenario 2 has an obstacle"
    assert (ob.x_m, ob.top_m) == (10333.0, 50.0), "Table 5: x = 10333 m, top 50 m"
    assert ob.clearance_margin_m == 10.0, "clearance margin 10 m"


def test_n_ticks_rounds_duration_to_the_nearest_tick():
    sc = load_scenario("scenario1")
    assert sc.replace(duration_s=5.0).n_ticks == 600, "5 s at 120 Hz"
    assert sc.replace(duration_s=5.004).n_ticks == 600, "0.48 tick rounds down"
    assert sc.replace(duration_s=5.005).n_ticks == 601, "0.6 tick rounds up"
    assert sc.replace(rate_hz=60).dt_s == 1.0 / 60, "dt_s follows rate_hz"


@pytest.mark.parametrize("name", shipped_names())
def test_to_dict_round_trips(name):
    sc = load_scenario(name)
    assert scenario_from_dict(sc.to_dict(), resolved=True) == sc, "from_dict(to_dict(sc)) == sc"


def test_to_dict_round_trips_non_default_nested_values():
    sc = load_scenario("scenario2")
    pid = dataclasses.replace(sc.controller.pid, k_h_degpm=0.3)
    sc = sc.replace(seed=7, controller=dataclasses.replace(sc.controller, pid=pid),
                    agents=sc.agents[:2])
    back = scenario_from_dict(sc.to_dict(), resolved=True)
    assert back == sc, "changed gains, seed and agent list survive the round trip"
    assert back.controller.pid.k_h_degpm == 0.3, "nested gain value kept"


@pytest.mark.parametrize(("text", "field", "says"), [c[1:] for c in BAD_FILES],
                         ids=[c[0] for c in BAD_FILES])
def test_bad_file_raises_naming_file_and_field(tmp_path: Path, text, field, says):
    assert_bad_file(tmp_path / "bad.toml", text, field, says)


def test_valid_base_document_loads(tmp_path: Path):
    path = tmp_path / "good.toml"
    path.write_text(_doc())
    sc = load_scenario(path)
    assert sc.agent_ids == ("A1", "A2"), "the base of the bad-file cases is itself valid"


def test_invalid_toml_syntax_names_the_file(tmp_path: Path):
    path = tmp_path / "broken.toml"
    path.write_text('name = "t\n')
    with pytest.raises(ScenarioError, match="not valid TOML") as info:
        load_scenario(path)
    assert str(info.value).startswith(f"{path}: "), "message names the file"


def test_missing_file_and_folder_name_the_path(tmp_path: Path):
    missing = tmp_path / "nosuch.toml"
    with pytest.raises(ScenarioError, match="no such scenario file") as info:
        load_scenario(missing)
    assert str(info.value).startswith(f"{missing}: "), "missing file: message names it"
    assert "scenario1" in str(info.value), "missing file: message lists the shipped scenarios"
    with pytest.raises(ScenarioError, match="is a folder") as info:
        load_scenario(tmp_path)
    assert str(info.value).startswith(f"{tmp_path}: "), "folder: message names it"


def test_scenario_from_dict_names_its_source():
    with pytest.raises(ScenarioError) as info:
        scenario_from_dict({"name": "t", "agents": [{"id": "A"}]}, source="api")
    assert str(info.value).startswith("api: agents[0].altitude_m: "), "source, then field"


def test_replace_validates_again():
    sc = load_scenario("scenario1")
    with pytest.raises(ScenarioError, match=r"duration_s: must be > 0\.0"):
        sc.replace(duration_s=-1)
    with pytest.raises(ScenarioError, match="finite"):
        sc.replace(duration_s=float("nan"))
    with pytest.raises(ScenarioError, match="log_divisor: 6 does not divide rate_hz 7"):
        sc.replace(rate_hz=7)
    short = sc.replace(duration_s=60.0)
    assert short.n_ticks == 7200 and sc.n_ticks == 38400, "replace copies; original unchanged"
    with pytest.raises(dataclasses.FrozenInstanceError):
        sc.duration_s = 1.0  # type: ignore[misc]


def test_nested_replace_works_and_is_validated_in_a_scenario():
    sc = load_scenario("scenario1")
    higher = dataclasses.replace(sc.agents[1], altitude_m=600.0)
    moved = sc.replace(agents=(sc.agents[0], higher, sc.agents[2]))
    assert moved.agents[1].altitude_m == 600.0 and moved.agents[1].id == "A2", "agent replaced"
    assert sc.agents[1].altitude_m == 460.0, "original agent unchanged"

    sunk = dataclasses.replace(sc.agents[1], altitude_m=-5.0)  # a part alone is not checked
    with pytest.raises(ScenarioError, match=r"agents\[1\]\.altitude_m: must be > 0"):
        sc.replace(agents=(sc.agents[0], sunk, sc.agents[2]))

    bad_pid = dataclasses.replace(sc.controller.pid, k_h_degpm=-1.0)
    with pytest.raises(ScenarioError, match=r"controller\.pid\.k_h_degpm: must be >= 0"):
        sc.replace(controller=dataclasses.replace(sc.controller, pid=bad_pid))
    with pytest.raises(ScenarioError, match=r"controller\.longitudinal: must be one of pid"):
        sc.replace(controller=dataclasses.replace(sc.controller, longitudinal="nosuch"))
    with pytest.raises(ScenarioError, match=r"agents\[1\]\.id: duplicate id 'A1'"):
        sc.replace(agents=(sc.agents[0], sc.agents[0]))


def test_scenario_built_in_code_uses_defaults_and_is_validated():
    sc = Scenario(name="code", agents=(AgentIC(id="A", altitude_m=100.0),))
    assert (sc.rate_hz, sc.log_divisor, sc.controller.rate_divisor) == (120, 6, 3), "defaults"
    with pytest.raises(ScenarioError, match="agents: at least one agent is required"):
        Scenario(name="code", agents=())


@pytest.mark.parametrize("changes", [
    {"duration_s": "5"},
    {"rate_hz": 120.0},
    {"seed": True},
    {"agents": [AgentIC(id="A", altitude_m=-5.0)]},
    {"aero_scale": {"Cmalpha": "1.1"}},
    {"aero_scale": {"Cmalpha": float("nan")}},
    {"dispersion": {"agents.x_m": {"dist": "normal", "sigma": 1.0}}},
], ids=["str-duration", "float-rate", "bool-seed", "list-of-agents-skips-checks",
        "str-factor", "nan-factor", "dict-for-distribution"])
def test_replace_rejects_wrong_types(changes):
    sc = load_scenario("scenario1")
    with pytest.raises(ScenarioError):
        sc.replace(**changes)


def test_a_request_the_code_would_ignore_is_an_error():
    from coland.api import apply_overrides
    from coland.controllers.fuzzy import spec

    sc = load_scenario("scenario1")
    with pytest.raises(ScenarioError, match="cannot be combined with controller 'pid'"):
        apply_overrides(sc, controller="pid", params=spec.TUNED)
    lf = dataclasses.replace(sc.coordination, mode="leader_follower", graph="ring")
    with pytest.raises(ScenarioError, match="coordination.graph: 'ring' has no effect"):
        sc.replace(coordination=lf)


def test_aero_scale_and_dispersion_round_trip_and_name_their_fields_in_code():
    from coland.harness.scenario.dispersion_table import Distribution

    sc = load_scenario("scenario1").replace(
        aero_scale={"Cmalpha": 1.05},
        dispersion={"agents.x_m": Distribution("uniform", low=-5.0, high=5.0)})
    d = sc.to_dict()
    assert d["aero_scale"] == {"Cmalpha": 1.05}
    assert d["dispersion"] == {"agents.x_m": {"dist": "uniform", "low": -5.0, "high": 5.0}}
    assert scenario_from_dict(d, resolved=True) == sc
    with pytest.raises(ScenarioError, match=r'dispersion\."agents\.x_m"\.sigma: must be >= 0'):
        sc.replace(dispersion={"agents.x_m": Distribution("normal", sigma=-1.0)})
    with pytest.raises(ScenarioError, match=r"expected Distribution, got dict"):
        sc.replace(dispersion={"agents.x_m": {"dist": "normal", "sigma": 1.0}})


def test_a_resolved_record_names_the_shipped_version_it_came_from():
    # run records (optimize.json) keep resolved scenarios; the chosen file's optimize_command
    # names them by version, so that a newer version cannot change what it rebuilds
    for name in ("scenario1.v1", "scenario1.v2", "scenario2.v2", "scenario3"):
        record = load_scenario(name).to_dict()
        assert shipped_version(record) == resolve_shipped(name)
    changed = load_scenario("scenario1.v2").to_dict()
    changed["seed"] = 1
    assert shipped_version(changed) is None, "a user's variant is no shipped version"
    assert shipped_version({"name": "not-shipped"}) is None
