"""The SUMO IDM preset (coax_client/sumo/preset.py) against a real server."""

from coax_client import HumanModelName, ParameterGrid, SessionConfig
from coax_client.sumo.network import IdmType
from coax_client.sumo.preset import sumo_idm_background, sumo_idm_human

IDM_FIELDS = ("a_max", "b", "time_gap", "min_gap", "delta", "b_max")


def test_the_sumo_preset_carries_the_vtypes_idm_constants_to_the_session(client):
    vtype = IdmType(accel=1.1, decel=2.2, tau=1.3, min_gap=2.5, delta=3.5, emergency_decel=7.0, max_speed=28.0)
    config = SessionConfig(parameters=[ParameterGrid("desired_velocity", 20, 30, 3)],
                           human=sumo_idm_human(vtype, model=HumanModelName.IDM),
                           background=sumo_idm_background(vtype))
    view = client.create_session(config)
    h, bg = view.config.human, view.config.background
    assert [getattr(h, f) for f in IDM_FIELDS] == [1.1, 2.2, 1.3, 2.5, 3.5, 7.0]
    assert [getattr(bg, f) for f in IDM_FIELDS] + [bg.v0] == [1.1, 2.2, 1.3, 2.5, 3.5, 7.0, 28.0]
    client.delete_session(view.id)


def test_the_sumo_drivers_default_idm_is_coaxs_default(client):
    # scenario1 sends no IDM constants: it relies on this.
    grid = [ParameterGrid("desired_velocity", 20, 30, 3)]
    preset = client.create_session(SessionConfig(parameters=grid, human=sumo_idm_human(IdmType())))
    default = client.create_session(SessionConfig(parameters=grid))
    assert [getattr(preset.config.human, f) for f in IDM_FIELDS] == [getattr(default.config.human, f) for f in IDM_FIELDS]
    for v in (preset, default):
        client.delete_session(v.id)
