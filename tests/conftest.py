"""Shared fixtures."""
import pytest

from exudyn_bevel.multibody.compiled import ENV_VARIABLE


@pytest.fixture(params=["native", "symbolic"])
def implementation(request, monkeypatch):
    """Run the test once with each implementation of the compiled mesh force (the native C++
    one must be built and usable here: CI builds it; ``native`` refuses otherwise)."""
    monkeypatch.setenv(ENV_VARIABLE, request.param)
    return request.param
