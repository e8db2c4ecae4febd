"""The client's enums against openapi/openapi.json, read now: each has exactly
the values of its schema (a value added to the server, such as a new parameter
name, fails here until the client has it), and every enum schema of the document
is one of the client's, or is named below as not modelled on purpose."""

import json

import pytest

from coax_client import (
    EndReason,
    EstimateKind,
    EvidenceCounting,
    Feature,
    GridScale,
    HumanModelName,
    Information,
    ParameterName,
    PlanMode,
    Solver,
    VehicleRole,
)

from conftest import REPO_ROOT

DOCUMENT = REPO_ROOT / "openapi" / "openapi.json"

# Schema name -> the client's enum.
ENUMS = {
    "EndReason": EndReason,
    "EstimateKind": EstimateKind,
    "EvidenceCounting": EvidenceCounting,
    "GridScale": GridScale,
    "HumanModelName": HumanModelName,
    "Information": Information,
    "ParameterName": ParameterName,
    "PlanMode": PlanMode,
    "Solver": Solver,
    "VehicleRole": VehicleRole,
}

# Enum schemas without an enum of their own in the client, and why.
NOT_MODELLED = {
    # `belief.prior` is "uniform" or a list of numbers: the client sends it as given.
    "PriorName": "belief.prior",
}


def schemas():
    return json.loads(DOCUMENT.read_text())["components"]["schemas"]


@pytest.mark.parametrize("name", sorted(ENUMS))
def test_each_enum_has_exactly_its_schemas_values(name):
    assert sorted(m.value for m in ENUMS[name]) == sorted(schemas()[name]["enum"])


def test_the_influence_features_are_the_objectives_keys():
    keys = schemas()["PlanRequest"]["properties"]["objective"]["propertyNames"]["enum"]
    assert sorted(f.value for f in Feature) == sorted(keys)


def test_every_enum_schema_of_the_document_is_known_to_the_client():
    enums = {name for name, schema in schemas().items() if "enum" in schema}
    assert enums - set(ENUMS) - set(NOT_MODELLED) == set()
