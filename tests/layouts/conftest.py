import pytest

from heronav.layouts import load_layout


@pytest.fixture(scope="module", autouse=True)
def _temporary_layout_cache(tmp_path_factory):
    """The layout tests read and write a temporary layout cache, never the user's."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("HERONAV_CACHE", str(tmp_path_factory.mktemp("heronav_cache")))
        yield


@pytest.fixture(scope="session")
def house():
    return load_layout("procthor/houses_20/house_3")


@pytest.fixture(scope="session")
def plan():
    return load_layout("r2v/0513fae730eaf65b98f9580d024d")
