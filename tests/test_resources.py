"""The helpers through which a test that needs something pip does not install skips (conftest.py):
a resource that cannot run here gives a skip naming it, why and what to install, never an error."""

import ctypes

import pytest

import conftest
from conftest import LIBTBB, RESOURCES, have, require, unavailable


@pytest.fixture
def fresh_probes():
    unavailable.cache_clear()
    yield
    unavailable.cache_clear()


@pytest.mark.parametrize("name", RESOURCES)
def test_a_resource_that_cannot_run_skips_the_test_with_its_reason(name, fresh_probes, monkeypatch):
    res = RESOURCES[name]
    monkeypatch.setitem(RESOURCES, name, conftest.Resource(res.what, res.remedy, lambda: "gone for the test"))
    assert not have(name)
    with pytest.raises(pytest.skip.Exception) as skipped:
        require(name)
    assert str(skipped.value.msg) == f"{res.what} cannot run here (gone for the test); {res.remedy}"


def test_a_resource_that_runs_does_not_skip(fresh_probes, monkeypatch):
    res = RESOURCES["gcc"]
    monkeypatch.setitem(RESOURCES, "gcc", conftest.Resource(res.what, res.remedy, lambda: None))
    assert have("gcc") and unavailable("gcc") is None
    require("gcc")


def _libtbb_loads() -> bool:
    try:
        ctypes.CDLL(LIBTBB)
        return True
    except OSError:
        return False


def test_ecos_is_unavailable_where_libtbb_cannot_load_and_the_reason_names_the_package(fresh_probes):
    """The probe imports ecospy in a fresh process: where libtbb.so.12 does not load, that fails
    with an OSError (which an ``except ImportError`` around the import in this process missed)."""
    if _libtbb_loads():
        assert have("ecos"), unavailable("ecos")
    else:
        reason = unavailable("ecos")
        assert reason is not None and LIBTBB in reason and "apt-get install libtbb12" in reason
