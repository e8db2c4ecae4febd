"""The SUMO driver's command line without running SUMO: flag parsing, its errors,
the help text, and the session config the flags produce."""

import pytest

from coax_client.sumo.__main__ import (
    _parser, config_from_args, main, parse_models, parse_rationality_grid, parse_speed_band,
)
from coax_client.sumo.scenario1 import Scenario1, Scenario1Config

BASE = ["scenario1", "--server", "http://127.0.0.1:9"]


def parse(*flags):
    return _parser().parse_args(BASE + list(flags))


def session_config(*flags):
    a = parse(*flags)
    return Scenario1(client=None, config=config_from_args(a)).session_config().to_dict()


def test_by_default_the_session_holds_the_one_human_model_and_the_servers_speed_band():
    config = session_config()
    assert config["human"]["model"] == "features"
    assert "robot" not in config
    assert session_config("--human-model", "idm", "--grid-min", "1")["human"]["model"] == "idm"


def test_models_and_robot_speed_become_the_sessions_human_model_list_and_robot_speed():
    config = session_config("--models", "features,idm", "--robot-speed", "15:25.5", "--grid-min", "1")
    assert config["human"]["model"] == ["features", "idm"]
    assert config["robot"] == {"speed": {"min": 15.0, "max": 25.5}}
    assert session_config("--robot-speed", "15:")["robot"] == {"speed": {"min": 15.0}}  # no maximum
    assert session_config("--models", "idm,features", "--grid-min", "1")["human"]["model"] == ["idm", "features"]


def test_parse_speed_band_and_models_accept_what_the_help_says():
    assert parse_speed_band("15:25") == (15.0, 25.0)
    assert parse_speed_band(" 0 : 0 ") == (0.0, 0.0)
    assert parse_speed_band("15:") == (15.0, None)
    assert parse_models("features, idm") == ["features", "idm"]
    assert parse_models("idm") == ["idm"]


@pytest.mark.parametrize("value, message", [
    ("20", "expected MIN:MAX"),
    (":20", "expected MIN:MAX"),
    ("a:b", "expected MIN:MAX"),
    ("15:25:30", "expected MIN:MAX"),
    ("nan:20", "finite"),
    ("-1:20", "MIN must be ≥ 0"),
    ("25:15", "MAX must be ≥ MIN"),
])
def test_a_bad_robot_speed_is_a_usage_error_naming_the_flag(value, message, capsys):
    with pytest.raises(SystemExit) as e:
        main(BASE + [f"--robot-speed={value}"])  # "=": argparse would take "-1:20" for a flag
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --robot-speed" in err and message in err, err


@pytest.mark.parametrize("value, message", [
    ("features,foo", "unknown model 'foo'"),
    ("features,features", "listed twice"),
    ("features,", "comma-separated"),
])
def test_bad_models_are_a_usage_error_naming_the_flag(value, message, capsys):
    with pytest.raises(SystemExit) as e:
        main(BASE + ["--models", value, "--grid-min", "1"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --models" in err and message in err, err


def test_models_and_human_model_are_exclusive_and_idm_needs_a_positive_grid(capsys):
    with pytest.raises(SystemExit) as e:
        main(BASE + ["--models", "features,idm", "--human-model", "idm"])
    assert e.value.code == 2 and "not allowed with" in capsys.readouterr().err
    with pytest.raises(SystemExit) as e:
        main(BASE + ["--models", "features,idm"])  # the default grid starts at 0
    assert e.value.code == 2 and "--grid-min must be > 0 with the idm model" in capsys.readouterr().err


def test_every_flag_has_help_and_no_help_line_shows_a_none_or_false_default(capsys):
    sub = parse().subparser
    for action in sub._actions:
        assert action.help and action.help.strip(), f"{action.option_strings} has no help"
    with pytest.raises(SystemExit) as e:
        main(["scenario1", "--help"])
    assert e.value.code == 0
    out = " ".join(capsys.readouterr().out.split())  # undo the help's line wrapping
    assert "--models NAME[,NAME]" in out and "--robot-speed MIN:MAX" in out
    assert "(default: None)" not in out and "(default: False)" not in out
    assert "(default: 60.0)" in out  # real defaults are still shown


def test_a_config_without_models_lists_its_one_model():
    assert Scenario1Config().model_names() == ["features"]
    assert Scenario1Config(models=["features", "idm"]).model_names() == ["features", "idm"]


def test_an_estimate_without_models_from_an_older_server_is_recorded_sensibly():
    from coax_client import Estimate

    old = Estimate.from_dict({"map": {"desired_velocity": 23.6}, "mean": {"desired_velocity": 23.6}})
    one = Scenario1(client=None, config=Scenario1Config(human_model="idm"))
    assert one._models_of(old) == ({"idm": 1.0}, "idm")  # one model holds all the mass
    several = Scenario1(client=None, config=Scenario1Config(models=["features", "idm"]))
    models, map_model = several._models_of(old)
    assert list(models) == ["features", "idm"] and all(v != v for v in models.values())  # NaN: unknown
    assert map_model == ""
    new = Estimate.from_dict({"map": {}, "mean": {}, "models": {"features": 0.25, "idm": 0.75}, "map_model": "idm"})
    assert several._models_of(new) == ({"features": 0.25, "idm": 0.75}, "idm")


def test_embedded_without_a_coax_binary_is_one_line_saying_what_to_do(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("COAX_BIN", raising=False)
    monkeypatch.setenv("PATH", str(tmp_path))  # no coax on it
    monkeypatch.chdir(tmp_path)  # outside the repository: no target/ above
    assert main(["scenario1", "--embedded", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert "--embedded" in err and "cargo build --release -p coax" in err, err
    assert "--coax-bin" in err and "--server URL" in err, err
    assert main(["scenario1", "--embedded", "--coax-bin", str(tmp_path / "nope"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "nope is not an executable coax binary" in err, err


def test_api_key_has_help_and_is_left_out_of_the_recorded_command():
    from coax_client.sumo.__main__ import _command_words

    assert "COAX_API_KEY" in (parse().subparser._option_string_actions["--api-key"].help or "")
    words = _command_words(["scenario1", "--api-key", "s3cret", "--api-key=s3cret", "--humans", "2"])
    assert "s3cret" not in " ".join(words) and "--api-key KEY" in words


# -- the SUMO human's car-following model, the session's evidence counting ----


def test_the_human_is_sumos_idm_unless_car_follow_model_names_another_of_sumos_models():
    assert config_from_args(parse()).human.car_follow_model == "IDM"
    for given, name in (("Krauss", "Krauss"), ("eidm", "EIDM"), ("W99", "W99"), ("acc", "ACC"),
                        ("kraussorig1", "KraussOrig1"), ("CC", "CC")):
        c = config_from_args(parse("--car-follow-model", given))
        assert c.human.car_follow_model == name
        assert c.background.car_follow_model == "IDM"  # the background stays SUMO's IDM


@pytest.mark.parametrize("value, message", [
    ("Kraus", "unknown SUMO car-following model 'Kraus': choose from IDM, IDMM, EIDM, Krauss"),
    ("", "unknown SUMO car-following model ''"),
    ("Rail", "Rail is not supported: SUMO's Rail model needs the Euler update"),
])
def test_a_car_follow_model_sumo_does_not_have_or_this_driver_cannot_run_is_a_usage_error(value, message, capsys):
    with pytest.raises(SystemExit) as e:
        main(BASE + ["--car-follow-model", value])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --car-follow-model" in err and message in err, err


def test_evidence_becomes_the_sessions_belief_evidence_and_is_left_to_the_server_by_default():
    assert "belief" not in session_config()
    assert session_config("--evidence", "independent")["belief"] == {"evidence": "independent"}
    assert session_config("--evidence", "tempered", "--mixing", "0.01")["belief"] == {
        "evidence": "tempered", "mixing": 0.01}
    assert session_config("--mixing", "0.01")["belief"] == {"mixing": 0.01}
    with pytest.raises(SystemExit) as e:
        parse("--evidence", "batch")
    assert e.value.code == 2


def test_a_rationality_grid_becomes_a_log_spaced_axis_after_the_desired_speeds():
    assert parse_rationality_grid("0.1:10:5") == (0.1, 10.0, 5)
    parameters = session_config("--rationality-grid", "0.1:10:5")["parameters"]
    assert [p["name"] for p in parameters] == ["desired_velocity", "rationality"]
    assert parameters[1] == {"name": "rationality", "min": 0.1, "max": 10.0, "count": 5, "scale": "log"}
    assert [p["name"] for p in session_config()["parameters"]] == ["desired_velocity"]  # β fixed


def test_estimated_nuisance_parameters_become_the_populations_grids_after_the_desired_speeds():
    parameters = session_config("--human-model", "idm", "--grid-min", "1", "--estimate", "time_gap,a_max,b",
                                "--rationality-grid", "0.1:10:5")["parameters"]
    assert [p["name"] for p in parameters] == ["desired_velocity", "time_gap", "a_max", "b", "rationality"]
    assert parameters[1:4] == [{"name": "time_gap", "min": 1.0, "max": 2.0, "count": 5},
                               {"name": "a_max", "min": 0.6, "max": 1.2, "count": 5},
                               {"name": "b", "min": 1.2, "max": 2.0, "count": 5}]
    assert [p["name"] for p in session_config("--estimate", "b")["parameters"]] == ["desired_velocity", "b"]


@pytest.mark.parametrize("value, message", [
    ("", "expected comma-separated nuisance parameters"),
    ("b,", "expected comma-separated nuisance parameters"),
    ("v0", "unknown nuisance parameter 'v0'"),
    ("desired_velocity", "unknown nuisance parameter 'desired_velocity'"),
    ("b,b", "'b' is listed twice"),
])
def test_a_bad_estimate_is_a_usage_error_naming_the_flag(value, message, capsys):
    with pytest.raises(SystemExit) as e:
        main(BASE + [f"--estimate={value}"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --estimate" in err and message in err, err


@pytest.mark.parametrize("value, message", [
    ("0.1:10", "expected MIN:MAX:COUNT"),
    ("a:10:5", "expected MIN:MAX:COUNT"),
    ("0.1:10:2.5", "expected MIN:MAX:COUNT"),
    ("0:10:5", "0 < MIN < MAX"),
    ("10:0.1:5", "0 < MIN < MAX"),
    ("0.1:inf:5", "0 < MIN < MAX"),
    ("0.1:10:1", "COUNT ≥ 2"),
])
def test_a_bad_rationality_grid_is_a_usage_error_naming_the_flag(value, message, capsys):
    with pytest.raises(SystemExit) as e:
        main(BASE + [f"--rationality-grid={value}"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "argument --rationality-grid" in err and message in err, err
