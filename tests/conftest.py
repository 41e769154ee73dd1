"""Shared fixtures: the FMUs, the .ssp and the paper report's runs, each made once per test session."""
import pytest

import cosim
from cosim.fmu.build import build_fmus
from cosim.reports import paper, sensitivity
from cosim.system.cache import CACHE_VARIABLE


@pytest.fixture(scope="session", autouse=True)
def build_cache(tmp_path_factory):
    """The build cache of this session's runs and of the commands its tests start, never the user's."""
    with pytest.MonkeyPatch.context() as patch:
        folder = tmp_path_factory.mktemp("build_cache")
        patch.setenv(CACHE_VARIABLE, str(folder))
        yield folder


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """{block: path} of freshly built FMUs (vehicle, fins, sensors, controller)."""
    return build_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def built_ssp(tmp_path_factory):
    """Path of a freshly built .ssp of the default variants."""
    return cosim.build(tmp_path_factory.mktemp("ssp"))


@pytest.fixture(scope="session")
def paper_results(built_ssp):
    """{scenario: RunResult} of every run of the paper report, run once as `uuv-cosim paper` does (about
    15 s); tests that need only the report's numbers take tests/data/paper_metrics.toml instead."""
    return paper.run_all(built_ssp)


@pytest.fixture(scope="session")
def paper_spread(paper_results):
    """The report's sensitivity runs (cosim.reports.sensitivity.compute), once (about 30 s)."""
    return sensitivity.compute(paper_results)
