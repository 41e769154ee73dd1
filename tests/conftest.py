"""Shared fixtures: the FMUs are built once per test session."""
import pytest

from cosim.fmu.build import build_fmus


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """{block: path} of freshly built FMUs (vehicle, fins, sensors, controller)."""
    return build_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def built_ssp(tmp_path_factory):
    """Path of a freshly built .ssp of the default variants."""
    from cosim import build
    return build(tmp_path_factory.mktemp("ssp"))


@pytest.fixture(scope="session")
def paper_results(built_ssp):
    """{scenario: RunResult} of every run of the paper report, run once as `uuv-cosim paper` does."""
    from cosim.reports import paper
    return paper.run_all(built_ssp)


@pytest.fixture(scope="session")
def paper_spread(paper_results):
    """The report's sensitivity runs (cosim.sensitivity.compute), once."""
    from cosim.reports import sensitivity
    return sensitivity.compute(paper_results)
