"""Scenarios from Python: the keys a file holds, changed copies, and the CLI's errors."""

from __future__ import annotations

import tomllib

import pytest

import scorbot_sim
from conftest import ROOT, SCENARIOS


def flatten(table: dict, prefix: str = "") -> dict:
    """The dotted keys of a parsed TOML table, written independently of the rig's."""
    out = {}
    for name, value in table.items():
        key = f"{prefix}{name}"
        if isinstance(value, dict):
            out.update(flatten(value, key + "."))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            for i, item in enumerate(value):
                out.update(flatten(item, f"{key}[{i}]."))
        else:
            out[key] = value
    return out


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_keys_hold_every_key_the_file_sets(path):
    scenario = scorbot_sim.Scenario.load(path)
    with open(path, "rb") as f:
        written = flatten(tomllib.load(f))
    keys = scenario.keys()
    for key, value in written.items():
        assert key in keys, key
        assert keys[key] == pytest.approx(value) if isinstance(value, float) else keys[key] == value
        assert scenario[key] == keys[key]


def test_properties_are_si(fig08):
    keys = fig08.keys()
    assert fig08.name == "fig08_path"
    assert fig08.setpoint_n == pytest.approx(keys["controller.setpoint_kgf"] * 9.80665)
    assert fig08.period_s == pytest.approx(1.0 / keys["controller.rate_hz"])
    assert fig08.tool_radius_m == pytest.approx(keys["tool.radius_mm"] * 1e-3)
    assert fig08.plant == "rapier"


def test_with_changes_changes_those_keys_and_only_those(fig08):
    changed = fig08.with_changes({"plant.friction": 0.3, "controller.setpoint_kgf": 0.8, "seed": 7})
    before, after = fig08.keys(), changed.keys()
    assert after["plant.friction"] == 0.3
    assert after["controller.setpoint_kgf"] == 0.8
    assert after["seed"] == 7
    assert changed.setpoint_n == pytest.approx(0.8 * 9.80665)
    different = {k for k in before if before[k] != after.get(k)}
    assert different == {"plant.friction", "controller.setpoint_kgf", "seed"}
    assert changed.path == fig08.path
    assert fig08.keys() == before, "the original is unchanged"


def file_error(tmp_path, scenario, key, value) -> str:
    """The error Scenario.load gives for a file holding the change (the CLI's loader)."""
    doc = scenario.to_toml()
    path = tmp_path / "changed.toml"
    table, leaf = key.rsplit(".", 1)
    lines = doc.splitlines()
    header = f"[{table}]"
    at = lines.index(header)
    end = next((i for i in range(at + 1, len(lines)) if lines[i].startswith("[")), len(lines))
    body = [l for l in lines[at + 1 : end] if not l.startswith(f"{leaf} =")]
    lines[at + 1 : end] = body + [f"{leaf} = {value}"]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(scorbot_sim.ScenarioError) as raised:
        scorbot_sim.Scenario.load(path)
    return str(raised.value).replace(str(path), str(scenario.path))


@pytest.mark.parametrize(
    "key, value, toml",
    [
        ("plant.friction", -0.5, "-0.5"),
        ("controller.setpoint_kgf", 0.0, "0.0"),
        ("tool.radius_mm", 40.0, "40.0"),
        ("controller.rate_hz", 1.0e9, "1.0e9"),
    ],
)
def test_a_bad_change_is_the_error_the_same_file_gives(tmp_path, fig08, key, value, toml):
    with pytest.raises(scorbot_sim.ScenarioError) as raised:
        fig08.with_changes({key: value})
    message = str(raised.value)
    assert str(fig08.path) in message and "\n" not in message
    assert message == file_error(tmp_path, fig08, key, toml)


def test_an_unknown_key_or_a_wrong_type_names_the_file_and_the_key(fig08):
    with pytest.raises(scorbot_sim.ScenarioError, match=r"fig08_path.toml: plant.frictoin: .*unknown field"):
        fig08.with_changes({"plant.frictoin": 0.3})
    with pytest.raises(scorbot_sim.ScenarioError, match=r"fig08_path.toml: plant.friction: .*invalid type"):
        fig08.with_changes({"plant.friction": "high"})
    with pytest.raises(scorbot_sim.ScenarioError, match=r"plant.friction: .*not a value a scenario holds"):
        fig08.with_changes({"plant.friction": object()})
    with pytest.raises(KeyError, match="no key `plant.mu`"):
        fig08["plant.mu"]


def test_a_file_that_cannot_be_read_names_it(tmp_path):
    with pytest.raises(scorbot_sim.ScenarioError, match="missing.toml: cannot read"):
        scorbot_sim.Scenario.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[plant\n')
    with pytest.raises(scorbot_sim.ScenarioError, match=r"bad.toml:2:"):
        scorbot_sim.Scenario.load(bad)


def test_a_change_that_leaves_the_range_is_refused_and_a_scenario_error_is_a_value_error(fig08):
    assert issubclass(scorbot_sim.ScenarioError, ValueError)
    with pytest.raises(ValueError):
        fig08.with_changes({"plant.friction": float("nan")})


def test_a_scenario_pickles_as_itself(fig08):
    # A scenario crosses to another process as itself: every key, its path (relative paths
    # in it resolve as before) and the run it makes.
    import pickle

    changed = fig08.with_changes({"plant.kind": "ideal", "drive.command_delay_ms": 12.5})
    again = pickle.loads(pickle.dumps(changed))
    assert again.keys() == changed.keys() and again.to_toml() == changed.to_toml()
    assert again.path == changed.path
    from test_run import without_wall_clock

    ran, ran_again = (scorbot_sim.run(s, recording=False) for s in (changed, again))
    assert without_wall_clock(ran.metrics) == without_wall_clock(ran_again.metrics)


def test_a_scenario_path_stands_wherever_a_scenario_does(fig08):
    # str or os.PathLike, loaded as Scenario.load loads it; anything else a TypeError that
    # names the argument.
    from scorbot_sim.pi_law import PiLaw

    path = fig08.path
    for given in (path, str(path)):
        assert scorbot_sim.BuiltinController(given).name == "fuzzy"
        with scorbot_sim.Rig(given) as rig:
            assert rig.period_s == fig08.period_s
        assert PiLaw(given).setpoint_n == fig08.setpoint_n
    for call in (
        lambda: scorbot_sim.run(42),
        lambda: scorbot_sim.Rig(42),
        lambda: scorbot_sim.BuiltinController(42),
        lambda: PiLaw(42),
    ):
        with pytest.raises(TypeError, match="scenario: expected a Scenario or the path"):
            call()
    with pytest.raises(scorbot_sim.ScenarioError, match="no_such.toml"):
        scorbot_sim.Rig("no_such.toml")
