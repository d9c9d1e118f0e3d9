"""Bad input gives a clear CaseError naming the field, the value and what is allowed."""

import math
import tomllib

import pytest

import railvib
from railvib import CaseError
from railvib.case import case_from_dict, example_text


@pytest.fixture
def data():
    return tomllib.loads(example_text("stiffness-step"))


def expect(data, field, *fragments):
    with pytest.raises(CaseError) as info:
        case_from_dict(data)
    msg = str(info.value)
    assert info.value.field == field, msg
    for f in fragments:
        assert f in msg, msg
    return msg


def test_reference_case_is_valid(data):
    assert case_from_dict(data).train.speed == 60.0


def test_missing_key(data):
    del data["track"]["rail"]["second_moment"]
    expect(data, "track.rail.second_moment", "missing", "m^4")


def test_unknown_key(data):
    data["train"]["velocity"] = 3
    expect(data, "train.velocity", "not a known key", "speed")


def test_wrong_type(data):
    data["track"]["length"] = "long"
    expect(data, "track.length", "'long'", "number")
    data["track"]["length"] = 100.0
    data["output"]["every"] = 1.5
    expect(data, "output.every", "1.5", "integer")


@pytest.mark.parametrize(
    "path, value",
    [
        (("train", "vehicles", 0, "body_mass"), 0.0),
        (("train", "vehicles", 0, "wheelset_mass"), -2400.0),
        (("track", "length"), -1.0),
        (("track", "element_length"), 0.0),
        (("track", "foundation", 0, "stiffness"), -1e8),
        (("train", "vehicles", 0, "primary_stiffness"), 0.0),
        (("solver", "time_step"), 0.0),
        (("solver", "time_step"), -1e-4),
        (("track", "rail", "youngs_modulus"), math.nan),
        (("train", "speed"), math.inf),
        (("contact", "restitution"), 1.5),
        (("contact", "restitution"), 0.0),
    ],
)
def test_out_of_range_values(data, path, value):
    node = data
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    field = ".".join(f"[{p}]" if isinstance(p, int) else p for p in path).replace(".[", "[")
    msg = expect(data, field, repr(value))
    assert "must" in msg


def test_element_length_must_divide_track(data):
    data["track"]["element_length"] = 0.3
    expect(data, "track.element_length", "0.3", "whole number of elements")


def test_foundation_overlap_and_gap(data):
    data["track"]["foundation"][1]["start"] = 45.0
    expect(data, "track.foundation[1].start", "overlaps")
    data["track"]["foundation"][1]["start"] = 55.0
    expect(data, "track.foundation[1].start", "gap")
    data["track"]["foundation"][1]["start"] = 50.0
    data["track"]["foundation"][1]["end"] = 90.0
    expect(data, "track.foundation[1].end", "track length 100")


def test_unknown_contact_law_and_vehicle_kind(data):
    data["contact"]["law"] = "hertzian"
    expect(data, "contact.law", "'hertzian'", "linear-hertz-damped")
    data["contact"]["law"] = "linear-hertz"
    data["train"]["vehicles"][0]["kind"] = "tram"
    expect(data, "train.vehicles[0].kind", "'tram'", "ten-dof")


def test_vehicles_must_not_overlap(data):
    data["train"]["vehicles"][0]["pitch"] = 15.0
    expect(data, "train.vehicles[0].pitch", "15.0", "extent 20")


def test_set_key_that_does_not_exist(reference_case):
    with pytest.raises(CaseError, match="does not exist"):
        reference_case.with_overrides({"train.sped": 80})
    with pytest.raises(CaseError, match="existing index 0..0"):
        reference_case.with_overrides({"train.vehicles[3].body_mass": 1.0})
    case = reference_case.with_overrides({"train.vehicles[0].body_mass": 30000.0, "contact.stiffness": 1e9})
    assert case.train.vehicles[0].body_mass == 30000.0 and case.contact.stiffness == 1e9


def test_unreadable_and_non_toml_files(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("this is [ not toml")
    with pytest.raises(CaseError, match="not valid TOML"):
        railvib.load_case(bad)
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00\x81")
    with pytest.raises(CaseError, match="cannot be read"):
        railvib.load_case(binary)
    with pytest.raises(CaseError, match="does not exist"):
        railvib.load_case(tmp_path / "missing.toml")
    with pytest.raises(CaseError, match="is a folder"):
        railvib.load_case(tmp_path)


def test_divergence_stops_with_a_message(reference_case):
    case = reference_case.with_overrides({"solver.scheme": "linear-acceleration", "solver.time_step": 2e-3})
    with pytest.raises(railvib.DivergenceError, match="diverged at step"):
        railvib.simulate(case)


def test_python_api_objects_are_checked_too(reference_case):
    import dataclasses

    bad = dataclasses.replace(reference_case, train=dataclasses.replace(reference_case.train, speed=-3.0))
    with pytest.raises(CaseError, match=r"train.speed = -3.0"):
        railvib.simulate(bad)


def test_contact_parameters_of_another_law_are_rejected(reference_case):
    with pytest.raises(CaseError, match="contact.stiffness"):
        reference_case.with_overrides({"contact.law": "hertz", "contact.stiffness": 1e9})
    with pytest.raises(CaseError, match="contact.hertz_constant"):
        reference_case.with_overrides({"contact.hertz_constant": 9e10})
    with pytest.raises(CaseError, match="contact.damping"):
        reference_case.with_overrides({"contact.damping": 1e5})
    with pytest.raises(CaseError, match="contact.indentation_speed"):
        reference_case.with_overrides({"contact.law": "hertz", "contact.indentation_speed": 0.5})
    with pytest.raises(CaseError, match=r"train.speed = -5.0"):
        reference_case.with_speed(-5.0)
