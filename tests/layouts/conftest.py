import pytest

from heronav.layouts import load_layout


@pytest.fixture(scope="session")
def house():
    return load_layout("procthor/houses_20/house_3")


@pytest.fixture(scope="session")
def plan():
    return load_layout("r2v/0513fae730eaf65b98f9580d024d")
