"""A launched controller's arguments, environment and settings file."""

import hashlib
import os

import pytest

from fleet import launch
from fleet.errors import BadInput, Mismatch


def test_arguments_win_over_the_environment():
    env = {"FLEET_DOMAIN": "envdom", "FLEET_EPOCH": "3", "FLEET_TAKEOVER": "handover"}
    a = launch.parse_launch(["--domain", "d1", "--epoch", "2", "--no-handover"], env)
    assert (a.domain, a.epoch, a.handover) == ("d1", 2, False)
    b = launch.parse_launch([], env)
    assert (b.domain, b.epoch, b.handover) == ("envdom", 3, True)
    c = launch.parse_launch([], {"FLEET_DOMAIN": "x", "FLEET_TAKEOVER": "rebuild"})
    assert c.handover is False and c.epoch == 1


def test_the_managers_rendering_of_the_standard_arguments_is_accepted():
    # What fleet_api::StandardArgs::to_args and to_env render for a restarted epoch (the
    # manager's controller_launch test asserts the same words): each alone says the same.
    argv = ["--domain", "run-1", "--epoch", "3", "--group", "candidate",
            "--scenario", "/out/scenario-e3.toml", "--scenario-sha256", "ab12", "--no-handover"]
    env = {"FLEET_DOMAIN": "run-1", "FLEET_EPOCH": "3", "FLEET_GROUP": "candidate",
           "FLEET_SCENARIO": "/out/scenario-e3.toml", "FLEET_SCENARIO_SHA256": "ab12",
           "FLEET_TAKEOVER": "rebuild", "FLEET_SCHEMA_VERSION": str(launch.SCHEMA_VERSION)}
    expected = launch.Launch("run-1", 3, "/out/scenario-e3.toml", "ab12", False, (), "candidate")
    assert launch.parse_launch(argv, {}) == expected
    assert launch.parse_launch([], env) == expected
    assert launch.parse_launch(argv, env) == expected


@pytest.mark.parametrize("argv, message", [
    ([], "no domain"),
    (["--domain", "d", "--epoch", "0"], "1 or more"),
    (["--domain", "d", "--epoch", "one"], "not a whole number"),
    (["--domain", "d", "--bogus"], "unrecognized arguments"),
    (["--domain", "d", "--scenario-sha256", "ab"], "needs --scenario"),
    (["--domain", "d", "--set", "scenario.duration=3"], "only controller"),
])
def test_bad_arguments_are_bad_input_naming_the_problem(argv, message):
    with pytest.raises(BadInput, match=message):
        launch.parse_launch(argv, {})


@pytest.mark.parametrize("domain, message", [
    ("a b", "may contain only"), ("x" * 49, "longer than 48"), ("", "empty")])
def test_a_bad_domain_is_bad_input_as_for_the_rust_controllers(domain, message):
    with pytest.raises(BadInput, match=message) as e:
        launch.parse_launch(["--domain", domain], {})
    assert e.value.exit_code == 2


def test_another_schema_from_the_manager_is_refused():
    with pytest.raises(Mismatch, match="FLEET_SCHEMA_VERSION=2"):
        launch.parse_launch(["--domain", "d"], {"FLEET_SCHEMA_VERSION": "2"})
    with pytest.raises(BadInput, match="FLEET_TAKEOVER=maybe"):
        launch.parse_launch(["--domain", "d"], {"FLEET_TAKEOVER": "maybe"})


def test_settings_come_from_the_files_controller_table(tmp_path):
    f = tmp_path / "s.toml"
    text = '[scenario]\nname = "x"\n[controller.parking]\nk1 = 0.8\nposition-tolerance = 0.04\n'
    f.write_text(text)
    sha = hashlib.sha256(text.encode()).hexdigest()
    s = launch.read_settings(str(f), sha)
    assert s == {"parking": {"k1": 0.8, "position-tolerance": 0.04}}
    with pytest.raises(BadInput, match="changed after the run started"):
        launch.read_settings(str(f), "0" * 64)
    with pytest.raises(BadInput, match="cannot read"):
        launch.read_settings(str(tmp_path / "missing.toml"), None)
    (tmp_path / "bad.toml").write_text("[controller\n")
    with pytest.raises(BadInput, match="bad.toml"):
        launch.read_settings(str(tmp_path / "bad.toml"), None)


def test_a_fifo_or_a_device_as_the_scenario_is_refused_at_once(tmp_path):
    fifo = tmp_path / "s.toml"
    os.mkfifo(fifo)
    # No writer: a blocking open would wait forever.
    with pytest.raises(BadInput, match="not a regular file"):
        launch.read_settings(str(fifo), None)
    with pytest.raises(BadInput, match="not a regular file"):
        launch.read_settings("/dev/zero", None)


def test_sets_lay_over_the_settings():
    base = {"parking": {"k1": 0.5, "k2": 1.2}}
    out = launch.apply_sets(base, ["controller.parking.k1=0.8", "controller.mine.name=fast"])
    assert out == {"parking": {"k1": 0.8, "k2": 1.2}, "mine": {"name": "fast"}}
    assert base == {"parking": {"k1": 0.5, "k2": 1.2}}


def test_settings_are_the_description_then_the_file_then_the_sets(tmp_path):
    from types import SimpleNamespace

    from fleet.runtime import Runtime

    f = tmp_path / "e2.toml"
    f.write_text("[controller.parking]\nk1 = 0.8\n")
    run = launch.parse_launch(["--domain", "d", "--scenario", str(f),
                               "--set", "controller.parking.k3=0.7"], {})
    rt = Runtime.__new__(Runtime)  # no node: only the settings
    rt.launch, rt.file_settings = run, launch.read_settings(str(f), None)
    fleet = SimpleNamespace(scenario={"controller": {
        "parking": {"k1": 0.5, "k2": 1.2, "k3": 0.8}, "tracking": {"kp": [2.0, 2.0]}}})
    assert rt.settings(fleet) == {
        "parking": {"k1": 0.8, "k2": 1.2, "k3": 0.7}, "tracking": {"kp": [2.0, 2.0]}}
    rt.launch, rt.file_settings = launch.parse_launch(["--domain", "d"], {}), None
    assert rt.settings(fleet) == fleet.scenario["controller"]


def _fleet_of_groups(*names):
    from types import SimpleNamespace

    import numpy as np

    from fleet.description import Group
    groups = tuple(Group(name=n, index=i, robots=np.array([i])) for i, n in enumerate(names))
    return SimpleNamespace(groups=groups, group=lambda name: next(
        (g for g in groups if g.name == name), None))


def test_the_group_is_the_named_one_or_the_only_one():
    a = launch.parse_launch(["--domain", "d", "--group", "right"], {"FLEET_GROUP": "left"})
    b = launch.parse_launch(["--domain", "d"], {"FLEET_GROUP": "left"})
    c = launch.parse_launch(["--domain", "d"], {"FLEET_GROUP": ""})
    assert (a.group, b.group, c.group) == ("right", "left", None)
    two = _fleet_of_groups("left", "right")
    assert launch.choose_group(two, "right").index == 1
    assert launch.choose_group(_fleet_of_groups("fleet"), None).name == "fleet"


@pytest.mark.parametrize("name, message", [
    ("middle", r"--group middle: .*no such controller group \(its groups: left, right\)"),
    (None, r"2 controller groups \(left, right\): say which .* --group NAME"),
])
def test_an_unknown_or_missing_group_among_several_is_bad_input_naming_them(name, message):
    with pytest.raises(BadInput, match=message) as e:
        launch.choose_group(_fleet_of_groups("left", "right"), name)
    assert e.value.exit_code == 2
