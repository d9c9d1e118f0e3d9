import dataclasses

import pytest

import railvib
from railvib import FoundationSegment, Rail, Track

RAIL_60E1 = Rail(youngs_modulus=2.1e11, second_moment=3038.3e-8, mass_per_length=60.21, count=2, retardation_time=0.0)


def uniform_track(length=100.0, element_length=0.5, stiffness=1.3e8, damping=0.0, boundary="clamped", rail=RAIL_60E1) -> Track:
    return Track(
        length=length,
        element_length=element_length,
        rail=rail,
        foundation=(FoundationSegment(start=0.0, end=length, stiffness=stiffness, damping=damping),),
        boundary=boundary,
    )


@pytest.fixture(scope="session")
def reference_case():
    return railvib.example_case("stiffness-step")


def replace(obj, **kw):
    return dataclasses.replace(obj, **kw)
