import pytest

from model import Evaluator, FrequencyGrid
from model.paper import configuration


@pytest.fixture(scope="session")
def evaluator():
    return Evaluator()


@pytest.fixture(scope="session")
def paper_models():
    return {name: configuration(name) for name in ("acs", "apr_ihps_original", "apr_ihps_optimized")}


@pytest.fixture(scope="session")
def fine_grid():
    return FrequencyGrid(n_points=4800)
